#!/usr/bin/env bash
# CLI end-to-end checks: bad input gives a clear message naming the input and a non-zero
# exit; jam output is certified by check; output does not depend on --threads.
set -u
J="$1"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
# Exit codes (README): 1 check found a bad packing, 2 bad input, 3 some seeds failed,
# 4 I/O error, 5 internal numeric failure. Each refusal below pins its code.
expect_fail() {  # expect_fail CODE "pattern" args... (pattern in stdout or stderr)
  local want="$1" pat="$2"; shift 2
  local out rc
  out=$("$J" "$@" 2>&1); rc=$?  # check reports on stdout, the others on stderr
  if [ $rc -ne "$want" ] || ! grep -qi -- "$pat" <<<"$out"; then
    echo "FAIL: jamfam $* -> rc=$rc, stderr: $out (wanted exit $want and /$pat/)"; fail=1
  fi
}
expect_fail 2 "even"        jam --n 7 --gamma 0.1 --seed 0
expect_fail 2 "even"        jam --n 0 --gamma 0.1 --seed 0
expect_fail 2 "too large"   jam --n 1000000 --gamma 0.1 --seed 0
expect_fail 2 "gamma"       jam --n 6 --gamma nan --seed 0
expect_fail 2 "gamma"       jam --n 6 --gamma inf --seed 0
expect_fail 2 "gamma"       jam --n 6 --gamma 1e300 --seed 0
expect_fail 2 "seed"        jam --n 6 --gamma 0.1 --seed -1
expect_fail 2 "seed"        jam --n 6 --gamma 0.1 --seed 9223372036854775807 --count 2
expect_fail 2 "count"       jam --n 6 --gamma 0.1 --seed 0 --count 0
expect_fail 4 "directory"   jam --n 6 --gamma 0.1 --seed 0 -o "$T/no/such/dir/out.jsonl"
expect_fail 2 "finish"      jam --n 6 --gamma 0.1 --seed 0 --finish maybe
expect_fail 4 "cannot open" check "$T/missing.jsonl"
: > "$T/empty.jsonl";          expect_fail 1 "empty"      check "$T/empty.jsonl"
echo "not json" > "$T/text.jsonl"; expect_fail 1 "not valid JSON" check "$T/text.jsonl"
expect_fail 2 "directory"   check "$T"
expect_fail 2 "--gamma (protocol 1), --phi"  ensemble --n 8 --seeds 0:4 --out "$T/e"
expect_fail 2 "--phi"       ensemble --n 8 --seeds 0:4 --phi 1.5 --out "$T/e"
expect_fail 2 "phi0"        ensemble --n 8 --seeds 0:4 --phi 0.3 --out "$T/e"
expect_fail 2 "--pure needs --phi" ensemble --n 8 --seeds 0:4 --gamma 0 --pure --out "$T/e"
expect_fail 2 "gamma-max"   ensemble --n 8 --seeds 0:4 --phi 0.7 --gamma-max 0 --out "$T/e"
expect_fail 2 "seeds"       ensemble --n 8 --seeds 4:4 --phi 0.7 --out "$T/e"
expect_fail 4 "does not exist" theory "$T/no-such-run" --out "$T/th"
mkdir -p "$T/emptyrun";   expect_fail 2 "none of p1.csv" theory "$T/emptyrun" --out "$T/th" --no-plot

# Spheres: --dim 3 packings are isostatic (Nc = 3 N' - 2) and certified by check.
"$J" jam --dim 3 --n 16 --gamma 0.1 --seed 0 --count 3 --threads 2 -q -o "$T/s3.jsonl" 2>/dev/null || { echo "FAIL: jam --dim 3"; fail=1; }
"$J" check "$T/s3.jsonl" >/dev/null || { echo "FAIL: check rejects 3D jam output"; fail=1; }
grep -q '"dim":3' "$T/s3.jsonl" || { echo "FAIL: 3D records without dim 3"; fail=1; }
expect_fail 2 "--dim"       jam --dim 4 --n 8 --gamma 0 --seed 0
expect_fail 2 "--dim"       shear --dim 1 --n 8 --phi 0.5 --seed 0
# Protocol 2 for spheres: the jammed ones certify; relax reads 3D records.
"$J" shear --dim 3 --n 16 --phi 0.58 --seed 0 --count 6 --gamma-max 0.5 --threads 2 -o "$T/sh3.jsonl" 2>/dev/null || { echo "FAIL: shear --dim 3"; fail=1; }
[ -s "$T/sh3.jsonl" ] && "$J" check "$T/sh3.jsonl" >/dev/null || { echo "FAIL: check rejects 3D shear output"; fail=1; }
"$J" relax "$T/sh3.jsonl" -o "$T/rl3.jsonl" 2>/dev/null || { echo "FAIL: relax of 3D records"; fail=1; }

# Enumerating spheres: a dim-3 catalogue, refused to a dim-2 run.
"$J" enumerate --dim 3 --n 16 --gamma 0 --seeds 0:6 -c "$T/c3.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate --dim 3"; fail=1; }
expect_fail 2 "dim = 3"     enumerate --n 16 --gamma 0 --seeds 0:2 -c "$T/c3.sqlite" -q
"$J" check "$T/s3.jsonl" --dim 3 >/dev/null || { echo "FAIL: check --dim 3 on 3D records"; fail=1; }
expect_fail 1 "dim = 3"     check "$T/s3.jsonl" --dim 2
expect_fail 2 "dim = 3"     relax "$T/s3.jsonl" --dim 2
expect_fail 2 "--dim"       check "$T/s3.jsonl" --dim 5
# Trace, families, stats and export read a sphere catalogue; a --dim that disagrees is refused.
"$J" enumerate --dim 3 --n 8 --gamma 0.3,0.32 --seeds 0:40 -c "$T/c8.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate --dim 3 n 8"; fail=1; }
for cmd in "trace $T/c8.sqlite -q" "stats $T/c8.sqlite --no-plot --out $T/s8" "families $T/c8.sqlite --no-plot --out $T/f8" "export $T/c8.sqlite -o $T/x8.jsonl"; do
  # shellcheck disable=SC2086
  "$J" $cmd --dim 3 2>/dev/null || { echo "FAIL: jamfam $cmd --dim 3"; fail=1; }
  # shellcheck disable=SC2086
  expect_fail 2 "holds dim = 3" $cmd --dim 2
done
[ "$(sqlite3 "$T/c8.sqlite" 'SELECT COUNT(*) FROM families')" -gt 0 ] || { echo "FAIL: no 3D families traced"; fail=1; }
# explore: bad input refused before the catalogue is opened for writing; a 3D graph closes.
expect_fail 4 "does not exist" explore "$T/none.sqlite"
expect_fail 2 "max-families"   explore "$T/c8.sqlite" --max-families -1
expect_fail 2 "threads"        explore "$T/c8.sqlite" --threads 0
expect_fail 2 "gamma-span"     explore "$T/c8.sqlite" --gamma-span nan
expect_fail 2 "holds dim = 3"  explore "$T/c8.sqlite" --dim 2
ex=$("$J" explore "$T/c8.sqlite" --dim 3 --no-mirror -q 2>&1) || { echo "FAIL: explore --dim 3: $ex"; fail=1; }
grep -q "the graph is closed" <<<"$ex" || { echo "FAIL: 3D explore did not close: $ex"; fail=1; }
grep -q " 0 mirror rounds" <<<"$ex" || { echo "FAIL: --no-mirror ran a mirror pass: $ex"; fail=1; }
# then with the mirror pass (the default): the 3D map closed under x -> -x as well
ex=$("$J" explore "$T/c8.sqlite" -q 2>&1) || { echo "FAIL: explore (mirror): $ex"; fail=1; }
grep -q "the graph is closed" <<<"$ex" || { echo "FAIL: 3D explore with the mirror pass did not close: $ex"; fail=1; }
grep -Eq " [1-9][0-9]* mirror rounds \([1-9]" <<<"$ex" || { echo "FAIL: 3D explore ran no mirror pass: $ex"; fail=1; }
grep -q '"end_types"' "$T/f8/summary.json" || { echo "FAIL: 3D families summary"; fail=1; }
# paths: bad input refused before the catalogue is opened; 3D paths run, certified (exit 0).
expect_fail 4 "does not exist" paths "$T/none.sqlite"
expect_fail 2 "span"           paths "$T/c8.sqlite" --span 0
expect_fail 2 "span"           paths "$T/c8.sqlite" --span nan
expect_fail 2 "max-paths"      paths "$T/c8.sqlite" --max-paths -1
expect_fail 2 "max-branches"   paths "$T/c8.sqlite" --max-branches 0
expect_fail 2 "holds dim = 3"  paths "$T/c8.sqlite" --dim 2
"$J" paths "$T/c8.sqlite" --span 0.2 --max-paths 3 --out "$T/p8" -q 2>/dev/null || { echo "FAIL: paths 3D"; fail=1; }
[ "$(grep -c . "$T/p8/paths.csv")" -gt 3 ] || { echo "FAIL: 3D paths.csv has no steps"; fail=1; }
grep -q '"paths": 3' "$T/p8/summary.json" || { echo "FAIL: 3D paths summary"; fail=1; }
# trace --shard / --merge: bad input refused; two shards of a 3D catalogue merged give the
# family tables of one pass (jamfam families' CSVs, byte for byte).
"$J" enumerate --dim 3 --n 8 --gamma 0.3,0.32 --seeds 0:40 -c "$T/d8.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate d8"; fail=1; }
expect_fail 2 "k/K"            trace "$T/d8.sqlite" --shard 2 --out "$T/sh.sqlite"
expect_fail 2 "1 <= k <= K"    trace "$T/d8.sqlite" --shard 3/2 --out "$T/sh.sqlite"
expect_fail 2 "go together"    trace "$T/d8.sqlite" --shard 1/2
expect_fail 2 "cannot be given together" trace "$T/d8.sqlite" --shard 1/2 --out "$T/sh.sqlite" --merge "$T/c8.sqlite"
expect_fail 2 "catalogue itself" trace "$T/d8.sqlite" --shard 1/2 --out "$T/d8.sqlite"
expect_fail 4 "does not exist" trace "$T/d8.sqlite" --merge "$T/none.sqlite"
expect_fail 2 "holds packings" trace "$T/d8.sqlite" --merge "$T/c8.sqlite"
for k in 1 2; do
  "$J" trace "$T/d8.sqlite" --shard $k/2 --out "$T/sh$k.sqlite" --threads 1 -q 2>/dev/null || { echo "FAIL: trace --shard $k/2"; fail=1; }
done
[ "$(sqlite3 "$T/d8.sqlite" 'SELECT COUNT(*) FROM families')" -eq 0 ] || { echo "FAIL: trace --shard wrote into the catalogue"; fail=1; }
mg=$("$J" trace "$T/d8.sqlite" --merge "$T/sh1.sqlite" "$T/sh2.sqlite" -q 2>&1) || { echo "FAIL: trace --merge: $mg"; fail=1; }
grep -Eq "[1-9][0-9]* of those traces taken from 2 shard files, 0 traced here" <<<"$mg" || { echo "FAIL: trace --merge summary: $mg"; fail=1; }
"$J" enumerate --dim 3 --n 8 --gamma 0.3,0.32 --seeds 0:40 -c "$T/e8.sqlite" -q 2>/dev/null && "$J" trace "$T/e8.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate + trace e8"; fail=1; }
"$J" families "$T/d8.sqlite" --no-plot --out "$T/fd8" 2>/dev/null && "$J" families "$T/e8.sqlite" --no-plot --out "$T/fe8" 2>/dev/null || { echo "FAIL: families after trace --merge"; fail=1; }
for f in families.csv points.csv links.csv; do
  cmp -s "$T/fd8/$f" "$T/fe8/$f" || { echo "FAIL: trace --merge of 2 shards: $f differs from one pass's"; fail=1; }
done
# explore across nodes (--plan, explore-work, --results): bad input refused; the loop a cluster
# runs, 2 shards per plan, on the traced d8 closes its graph with the family tables one explore
# of e8 stores (CSVs byte for byte).
expect_fail 2 "plan-min"        explore "$T/d8.sqlite" --plan "$T/plan.jsonl" --plan-min 0
expect_fail 2 "needs --plan"    explore "$T/d8.sqlite" --plan-min 4
expect_fail 4 "is a directory"  explore "$T/d8.sqlite" --plan "$T"
expect_fail 2 "not an explore plan" explore "$T/d8.sqlite" --plan "$T/d8.sqlite"
expect_fail 4 "do not exist"    explore "$T/d8.sqlite" --results "$T/none.sqlite"
expect_fail 2 "catalogue itself" explore "$T/d8.sqlite" --results "$T/d8.sqlite"
expect_fail 2 "holds packings"  explore "$T/d8.sqlite" --results "$T/e8.sqlite"
expect_fail 2 "no explore results" explore "$T/d8.sqlite" --results "$T/sh1.sqlite"
expect_fail 4 "does not exist"  explore-work "$T/none.jsonl" --shard 1/2 --out "$T/r.sqlite"
printf '{"format":"jamfam-explore-plan-1","dim":3,"N":8,"params":{},"items":2}\n' >"$T/cut.jsonl"  # the items lost
expect_fail 2 "cut short"       explore-work "$T/cut.jsonl" --shard 1/2 --out "$T/r.sqlite"
expect_fail 2 "k/K"             explore-work "$T/cut.jsonl" --shard 2 --out "$T/r.sqlite"
"$J" explore "$T/e8.sqlite" -q 2>/dev/null || { echo "FAIL: explore e8"; fail=1; }
rounds=0
for R in $(seq 1 40); do
  res=()
  for f in "$T"/res-*.sqlite; do [ -e "$f" ] && res+=("$f"); done
  ex=$("$J" explore "$T/d8.sqlite" --plan "$T/plan-$R.jsonl" --plan-min 4 ${res[0]:+--results "${res[@]}"} -q 2>&1) || { echo "FAIL: explore --plan round $R: $ex"; fail=1; break; }
  [ -s "$T/plan-$R.jsonl" ] || break
  grep -q "plan written to" <<<"$ex" || { echo "FAIL: explore --plan summary: $ex"; fail=1; }
  rounds=$R
  for k in 1 2; do
    "$J" explore-work "$T/plan-$R.jsonl" --shard $k/2 --out "$T/res-$R-$k.sqlite" --threads 1 -q || { echo "FAIL: explore-work round $R shard $k"; fail=1; }
  done
done
grep -q "the graph is closed" <<<"$ex" && [ "$rounds" -gt 3 ] || { echo "FAIL: explore across nodes did not close in $rounds rounds: $ex"; fail=1; }
"$J" families "$T/d8.sqlite" --no-plot --out "$T/fd8x" 2>/dev/null && "$J" families "$T/e8.sqlite" --no-plot --out "$T/fe8x" 2>/dev/null || { echo "FAIL: families after explore"; fail=1; }
for f in families.csv points.csv links.csv; do
  cmp -s "$T/fd8x/$f" "$T/fe8x/$f" || { echo "FAIL: explore across nodes: $f differs from one explore's"; fail=1; }
done
"$J" check "$T/x8.jsonl" >/dev/null || { echo "FAIL: exported 3D records do not pass check"; fail=1; }
"$J" export "$T/c8.sqlite" --format xyz -o "$T/x8.xyz" 2>/dev/null || { echo "FAIL: export xyz 3D"; fail=1; }
grep -q 'pbc="T T T"' "$T/x8.xyz" || { echo "FAIL: 3D xyz without pbc T T T"; fail=1; }

# The Ipopt finder: certified by check, the same for 1 and 2 threads (solves are serialised).
"$J" jam --n 6 --gamma 0.2 --seed 0 --count 3 --finish ipopt --threads 1 -q -o "$T/i1.jsonl" 2>/dev/null || { echo "FAIL: jam ipopt"; fail=1; }
"$J" jam --n 6 --gamma 0.2 --seed 0 --count 3 --finish ipopt --threads 2 -q -o "$T/i2.jsonl" 2>/dev/null || { echo "FAIL: jam ipopt threads"; fail=1; }
cmp -s "$T/i1.jsonl" "$T/i2.jsonl" || { echo "FAIL: ipopt output depends on --threads"; fail=1; }
"$J" check "$T/i1.jsonl" >/dev/null || { echo "FAIL: check rejects ipopt output"; fail=1; }

# A good run: certified by check, no temporary file left, identical for 1 and 2 threads.
"$J" jam --n 6 --gamma 0.3 --seed 10 --count 6 --threads 1 -q -o "$T/a.jsonl" 2>/dev/null || { echo "FAIL: jam"; fail=1; }
"$J" jam --n 6 --gamma 0.3 --seed 10 --count 6 --threads 2 -q -o "$T/b.jsonl" 2>/dev/null || { echo "FAIL: jam threads"; fail=1; }
cmp -s "$T/a.jsonl" "$T/b.jsonl" || { echo "FAIL: output depends on --threads"; fail=1; }
! ls -A "$T" | grep -q "^\." || { echo "FAIL: temporary file left behind: $(ls -A "$T")"; fail=1; }
"$J" check "$T/a.jsonl" >/dev/null || { echo "FAIL: check rejects jam output"; fail=1; }
[ "$(wc -l < "$T/a.jsonl")" -eq 6 ] || { echo "FAIL: expected 6 records"; fail=1; }

# Truncated file: check names the line; a tampered phi fails with exit 1.
head -c 500 "$T/a.jsonl" > "$T/cut.jsonl"; expect_fail 1 "cut.jsonl:1" check "$T/cut.jsonl"
sed '2s/"phi":0\./"phi":0.1/' "$T/a.jsonl" > "$T/tampered.jsonl"
"$J" check "$T/tampered.jsonl" >/dev/null 2>&1; rc=$?
[ $rc -eq 1 ] || { echo "FAIL: tampered phi: rc=$rc, wanted 1"; fail=1; }
# relax runs on the same file and writes one record per input.
"$J" relax "$T/a.jsonl" -o "$T/r.jsonl" || { echo "FAIL: relax"; fail=1; }
[ "$(wc -l < "$T/r.jsonl")" -eq 6 ] || { echo "FAIL: relax record count"; fail=1; }
"$J" --help >/dev/null && "$J" jam --help >/dev/null && "$J" check --help >/dev/null && "$J" relax --help >/dev/null \
  || { echo "FAIL: --help"; fail=1; }
# Protocol 2: jammed packings pass check; bad phi is refused.
"$J" shear --n 6 --phi 0.76 --seed 0 --count 8 --threads 2 -o "$T/s.jsonl" 2> "$T/s.log" || { echo "FAIL: shear"; cat "$T/s.log"; fail=1; }
if [ -s "$T/s.jsonl" ]; then "$J" check "$T/s.jsonl" >/dev/null || { echo "FAIL: check rejects shear output"; fail=1; }; fi
grep -q "[1-9][0-9]* jammed by shear" "$T/s.log" || { echo "FAIL: shear summary (no packing jammed by shear)"; fail=1; }
expect_fail 2 "phi"          shear --n 6 --phi 1.5 --seed 0
[ $fail -eq 0 ] && echo "cli_test: all passed"
exit $fail
