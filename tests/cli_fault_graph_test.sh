#!/usr/bin/env bash
# Fault script, round 2 (issue 32): directory outputs, the family tables, concurrent writers of
# families, and the parsing cases found by trying jamfam as a careless user would. Each block
# reproduces a case of the issue (its number in brackets) and pins how jamfam must behave.
# Needs the sqlite3 shell (scripts/install-deps.sh installs it) and flock(1) (util-linux).
set -u
J="$1"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
for tool in sqlite3 flock timeout; do
  command -v "$tool" >/dev/null || { echo "FAIL: $tool is needed (scripts/install-deps.sh)"; exit 1; }
done
# shellcheck source=tests/cli_expect.sh
. "$(dirname "$0")/cli_expect.sh"  # expect_out CODE PATTERN ARGS..., same_bytes LABEL FILE COPY
families() { sqlite3 "$1" "SELECT COUNT(*) FROM families"; }

C="$T/c6"
"$J" enumerate --n 6 --gamma 0,0.25 --seeds 0:200 -c "$C" -q 2>/dev/null || { echo "FAIL: enumerate"; fail=1; }
"$J" trace "$C" -q 2>/dev/null && "$J" explore "$C" -q 2>/dev/null || { echo "FAIL: trace/explore"; fail=1; }
cp "$C" "$T/c6.copy"

# [5] explore leaves no write-ahead log with pages the file lacks: a plain copy is the catalogue.
[ ! -s "$C-wal" ] || { echo "FAIL: explore left a non-empty '$C-wal' ($(stat -c %s "$C-wal") bytes)"; fail=1; }
[ "$(families "$T/c6.copy")" = "$(families "$C")" ] || { echo "FAIL: a copy of the catalogue lacks families"; fail=1; }

# [1] A table in an --out directory that is a link to the catalogue is refused (exit 2), for
# every file a directory output writes; the catalogue keeps its bytes.
"$J" ensemble --n 6 --seeds 0:6 --gamma 0 --out "$T/ens" 2>/dev/null || { echo "FAIL: ensemble"; fail=1; }
cp "$T/ens/p1.csv" "$T/p1.copy"
for f in hits.csv saturation.csv summary.json; do
  rm -rf "$T/o" && mkdir "$T/o" && ln -s "$C" "$T/o/$f"
  expect_out 2 "is the input" stats "$C" --out "$T/o" --no-plot
  same_bytes "stats through a link $f" "$C" "$T/c6.copy"
  [ "$(ls "$T/o")" = "$f" ] || { echo "FAIL: a refused stats wrote $(ls "$T/o")"; fail=1; }
done
for f in families.csv points.csv links.csv summary.json; do
  rm -rf "$T/o" && mkdir "$T/o" && ln -s "$C" "$T/o/$f"
  expect_out 2 "is the input" families "$C" --out "$T/o" --no-plot
  same_bytes "families through a link $f" "$C" "$T/c6.copy"
done
rm -rf "$T/o" "$T/o2" && mkdir "$T/o" "$T/o2" && ln -s "$C" "$T/o2/points.csv"
expect_out 2 "is the input" families "$C" --out "$T/o" --csv "$T/o2" --no-plot
same_bytes "families --csv through a link" "$C" "$T/c6.copy"
for f in paths.csv summary.json; do
  rm -rf "$T/o" && mkdir "$T/o" && ln -s "$C" "$T/o/$f"
  expect_out 2 "is the input" paths "$C" --out "$T/o" -q
  same_bytes "paths through a link $f" "$C" "$T/c6.copy"
done
rm -rf "$T/o" && mkdir "$T/o" && ln -s "$T/ens/p1.csv" "$T/o/p1_summary.csv"
expect_out 2 "is the input" theory "$T/ens" --out "$T/o" --no-plot
same_bytes "theory through a link" "$T/ens/p1.csv" "$T/p1.copy"

# [10] A directory output is all or nothing: a FIFO among its targets leaves none of the tables.
rm -rf "$T/o" && mkdir "$T/o" && mkfifo "$T/o/summary.json"
expect_out 4 "not a regular file" stats "$C" --out "$T/o" --no-plot
[ "$(ls -A "$T/o")" = "summary.json" ] || { echo "FAIL: a failed stats left $(ls -A "$T/o")"; fail=1; }
rm -rf "$T/o" && mkdir "$T/o" && mkfifo "$T/o/summary.json"
expect_out 4 "not a regular file" paths "$C" --out "$T/o" -q
[ "$(ls -A "$T/o")" = "summary.json" ] || { echo "FAIL: a failed paths left $(ls -A "$T/o")"; fail=1; }

# [20] One directory for --out and --csv: the tables are written once, exit 0.
rm -rf "$T/o" && mkdir "$T/o"
expect_out 0 "families" families "$C" --out "$T/o" --csv "$T/o" --no-plot

# [18] -o a dangling symlink: the file it names is created, the link stays a link.
ln -s "$T/made.jsonl" "$T/dangling"
"$J" jam --n 6 --gamma 0.1 --seed 0 -q -o "$T/dangling" 2>/dev/null || { echo "FAIL: jam -o dangling link"; fail=1; }
[ -L "$T/dangling" ] && [ -s "$T/made.jsonl" ] || { echo "FAIL: -o a dangling link replaced the link"; fail=1; }

# [2] Family tables that contradict themselves: every reader refuses (exit 4, naming the
# table), never a crash; check fails (exit 1) and says what.
damaged() {  # damaged LABEL SQL "check pattern"
  cp "$T/c6.copy" "$T/d"
  sqlite3 "$T/d" "$2"
  local cmd
  for cmd in "families $T/d --out $T/do --no-plot" "trace $T/d -q" "explore $T/d -q" "paths $T/d --out $T/dp -q"; do
    # shellcheck disable=SC2086
    out=$("$J" $cmd 2>&1); rc=$?
    case $rc in 0|4) ;; *) echo "FAIL: $1: jamfam $cmd -> rc=$rc: $(head -c 300 <<<"$out")"; fail=1 ;; esac
  done
  expect_out 1 "$3" check "$T/d"
}
damaged "orphan member" "INSERT INTO family_members VALUES (999999, 99999)" "naming a family not in families"
damaged "orphan points" "INSERT INTO family_points SELECT 77777, k, gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, \
min_force, min_gap FROM family_points WHERE family_id = 1" "family_points rows of a family not in families: 77777"
damaged "orphan keys" "INSERT INTO family_keys VALUES (66666, 0, 'x')" "family_keys rows"
damaged "orphan link" "INSERT INTO family_links SELECT 88888, side, gamma, network_key, direction, is_self, continues \
FROM family_links LIMIT 1" "family_links rows"
damaged "orphan snapshot" "INSERT INTO family_snapshots SELECT 88888, gamma, snapshot FROM family_snapshots LIMIT 1" \
  "family_snapshots rows"
damaged "no points" "DELETE FROM family_points WHERE family_id = 3" "family 3 has 0 points"
damaged "unknown start" "UPDATE families SET start_packing_id = 99999 WHERE family_id = 2" \
  "starting from a packing not in packings"
cp "$T/c6.copy" "$T/d" && sqlite3 "$T/d" "INSERT INTO family_members VALUES (999999, 99999)"
expect_out 4 "family_members has rows of family 99999" families "$T/d" --out "$T/do" --no-plot
cp "$T/c6.copy" "$T/d" && sqlite3 "$T/d" "DELETE FROM family_points WHERE family_id = 3"
expect_out 4 "family 3 has 0 points" paths "$T/d" --out "$T/dp" -q
cp "$T/c6.copy" "$T/d" && sqlite3 "$T/d" "UPDATE families SET start_packing_id = 99999 WHERE family_id = 2"
expect_out 4 "starts from packing 99999" paths "$T/d" --out "$T/dp" -q

# [4] Edited family rows: check re-derives what the tables claim and names the family.
edited() {  # edited SQL "pattern"
  cp "$T/c6.copy" "$T/e"
  sqlite3 "$T/e" "$1"
  expect_out 1 "$2" check "$T/e"
}
edited "UPDATE families SET gamma_max = gamma_max + 0.01 WHERE family_id = 5" "family 5: gamma range"
edited "UPDATE families SET phi_min = phi_min - 0.001 WHERE family_id = 5" "family 5: phi range"
# a point's phi, where a snapshot lets check re-derive it
edited "UPDATE family_points SET phi = phi + 1e-6 WHERE family_id = 5 AND gamma = (SELECT gamma FROM \
family_snapshots WHERE family_id = 5 ORDER BY gamma LIMIT 1 OFFSET 1)" "family 5: re-derived at its snapshot"
edited "UPDATE families SET mirror_family_id = 99999 WHERE family_id = 5" "mirror_family_id is not a family"
edited "UPDATE family_links SET gamma = gamma + 0.1 WHERE rowid = (SELECT MIN(rowid) FROM family_links)" "link at gamma"
edited "UPDATE family_keys SET network_key = 'x' WHERE family_id = 5 AND k = 0" "family 5: its key in window 0"
edited "UPDATE families SET end_low_record = '{bad' WHERE family_id = 5" "family 5: an end record is not JSON"
edited "UPDATE families SET params = 'nonjson' WHERE family_id = 5" "family 5: params is not JSON"
edited "INSERT INTO families SELECT NULL, network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, \
end_low, end_high, detail_low, detail_high, fit_ok, A, gamma0, phi0, fit_rms, fit_max_residual, sigma_A, sigma_gamma0, \
sigma_phi0, params, end_low_record, end_high_record, probe_gamma, probe_phi, mirror_key, NULL, origin_family_id, \
origin_side FROM families WHERE family_id = 5; INSERT INTO family_keys SELECT (SELECT MAX(family_id) FROM families), \
k, network_key FROM family_keys WHERE family_id = 5; INSERT INTO family_points SELECT (SELECT MAX(family_id) FROM \
families), k, gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap FROM family_points WHERE \
family_id = 5" "stored twice"
# a resumed writer removes what two writers at once left (the family stored twice), and check passes
"$J" trace "$T/e" -q 2>"$T/tr.err" || { echo "FAIL: trace on a catalogue with a duplicate: $(cat "$T/tr.err")"; fail=1; }
grep -q "removed 1 families stored twice" "$T/tr.err" || { echo "FAIL: trace did not remove the duplicate: $(cat "$T/tr.err")"; fail=1; }
expect_out 0 "family tables ok" check "$T/e"
[ "$(families "$T/e")" = "$(families "$T/c6.copy")" ] || { echo "FAIL: the duplicate's removal left $(families "$T/e") families"; fail=1; }
# a member moved onto another family (it does not lie on it)
edited "UPDATE family_members SET family_id = (SELECT MIN(family_id) FROM families WHERE family_id != \
(SELECT family_id FROM family_members LIMIT 1)) WHERE packing_id = (SELECT packing_id FROM family_members LIMIT 1)" \
  "does not lie on it"
# a snapshot moved along its curve: the re-derived packing is not on the stored curve
edited "UPDATE family_points SET phi = phi + 1e-4 WHERE family_id = 7" "family 7"
expect_out 0 "family tables ok" check "$T/c6.copy"

# [3] One writer of families at a time: a second trace, explore or paths beside one that holds
# the lock is refused at once (exit 4), the file untouched; the lock dies with its holder.
C8="$T/c8"
"$J" enumerate --n 8 --gamma 0,0.25 --seeds 0:200 -c "$C8" -q 2>/dev/null || { echo "FAIL: enumerate N = 8"; fail=1; }
cp "$C8" "$T/c8.solo"
"$J" trace "$T/c8.solo" -q 2>/dev/null
solo=$(families "$T/c8.solo")
cp "$C8" "$T/c8.before"

# [6] A resumed explore is one run, ids included: stopped by --max-families (checked between
# rounds), and killed with SIGKILL at moments inside its rounds, each then run again to the end.
fam_rows() { sqlite3 "$1" "SELECT family_id, network_key, gamma_min, gamma_max, origin_family_id, origin_side,
  mirror_family_id FROM families ORDER BY family_id"; }
cp "$T/c8.before" "$T/c8one" && "$J" explore "$T/c8one" -q 2>/dev/null
fam_rows "$T/c8one" >"$T/rows.one"
[ -s "$T/rows.one" ] || { echo "FAIL: no family rows read"; fail=1; }
cp "$T/c8.before" "$T/c8b"
expect_out 0 "stopped by --max-families" explore "$T/c8b" --max-families 100
expect_out 0 "the graph is closed" explore "$T/c8b"
fam_rows "$T/c8b" >"$T/rows.b"
cmp -s "$T/rows.one" "$T/rows.b" || { echo "FAIL: N = 8: explore --max-families 100, then explore: other families or ids"; fail=1; }
cp "$T/c8.before" "$T/c8k" && "$J" trace "$T/c8k" -q 2>/dev/null
seeded=$(families "$T/c8k")
for more in 15 60 150; do  # kill once this many families beyond the seeded ones are committed
  "$J" explore "$T/c8k" -q 2>/dev/null & pid=$!
  for _ in $(seq 400); do
    [ "$(families "$T/c8k")" -ge $((seeded + more)) ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.02
  done
  kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
done
expect_out 0 "" explore "$T/c8k" -q
fam_rows "$T/c8k" >"$T/rows.k"
cmp -s "$T/rows.one" "$T/rows.k" || { echo "FAIL: explore killed 3 times, then run again: other families or ids"; fail=1; }

exec 9>>"$C8.lock"  # this shell holds the lock (jamfam inherits the descriptor, not the lock)
flock -n 9 || { echo "FAIL: cannot take the lock for the test"; fail=1; }
for cmd in "trace $C8 -q" "explore $C8 -q" "paths $C8 --out $T/p8 -q"; do
  # shellcheck disable=SC2086
  expect_out 4 "in use by another writer" $cmd
done
same_bytes "a refused family writer" "$C8" "$T/c8.before"
exec 9>&-
# two traces at once: each exits 0 or 4, and the families are those of one run
"$J" trace "$C8" -q 2>/dev/null & a=$!
"$J" trace "$C8" -q 2>/dev/null & b=$!
wait $a; ra=$?; wait $b; rb=$?
for rc in $ra $rb; do [ "$rc" -eq 0 ] || [ "$rc" -eq 4 ] || { echo "FAIL: concurrent trace rc=$rc"; fail=1; }; done
"$J" trace "$C8" -q 2>/dev/null
[ "$(families "$C8")" = "$solo" ] || { echo "FAIL: two traces stored $(families "$C8") families, one $solo"; fail=1; }
# a writer killed with -9 leaves no lock behind
"$J" explore "$C8" -q 2>/dev/null & k=$!
sleep 0.3; kill -9 $k 2>/dev/null; wait $k 2>/dev/null
expect_out 0 "explore" explore "$C8" -q

# [8] A plan that is not a regular file (a FIFO would block the read forever): exit 4.
mkfifo "$T/pf"
out=$(timeout 20 "$J" explore "$C" --plan "$T/pf" -q 2>&1); rc=$?
[ $rc -eq 4 ] && grep -q "not a regular file" <<<"$out" || { echo "FAIL: explore --plan FIFO -> rc=$rc: $out"; fail=1; }
out=$(timeout 20 "$J" explore-work "$T/pf" --shard 1/1 --out "$T/r.sqlite" -q 2>&1); rc=$?
[ $rc -eq 4 ] && grep -q "not a regular file" <<<"$out" || { echo "FAIL: explore-work FIFO -> rc=$rc: $out"; fail=1; }
# [14] directories where files belong are I/O errors (exit 4)
mkdir "$T/pd"
expect_out 4 "is a directory" explore "$C" --plan "$T/pd" -q

# [12] Integers beyond their range, or not plain integers, are refused by value, never clamped.
expect_out 2 "99999999999999999999" jam --n 6 --gamma 0.1 --seed 99999999999999999999
expect_out 2 "1e20" jam --n 6 --gamma 0.1 --seed 0 --count 1e20
expect_out 2 "takes an integer" jam --n 6 --gamma 0.1 --seed +1

# [16] --help and --version to a full device: exit 4.
if [ -w /dev/full ]; then
  for a in --help --version "jam --help"; do
    # shellcheck disable=SC2086
    "$J" $a > /dev/full 2>/dev/null; rc=$?
    [ $rc -eq 4 ] || { echo "FAIL: jamfam $a > /dev/full -> rc=$rc"; fail=1; }
  done
else
  echo "skipped: /dev/full is not writable here"
fi

# [7] merge refuses catalogues of other protocol params, or one cell under two gammas (exit 2,
# naming the field or both gammas); nothing is written.
"$J" enumerate --n 6 --gamma 0.1 --seeds 0:20 -c "$T/m1" -q 2>/dev/null
"$J" enumerate --n 6 --gamma 0.1 --seeds 20:40 -c "$T/m2" -q --protocol '{"dphi0": 0.002}' 2>/dev/null
"$J" enumerate --n 6 --gamma 1.1 --seeds 0:20 -c "$T/m3" -q 2>/dev/null
expect_out 2 "protocol/dphi0" merge "$T/m1" "$T/m2" -o "$T/mm"
expect_out 2 "same cell" merge "$T/m1" "$T/m3" -o "$T/mm"
[ ! -e "$T/mm" ] || { echo "FAIL: a refused merge wrote its output"; fail=1; }
cp "$T/m1" "$T/m1.copy"
expect_out 2 "protocol/dphi0" merge "$T/m2" -o "$T/m1"
same_bytes "a refused merge into an existing output" "$T/m1" "$T/m1.copy"
expect_out 0 "merge" merge "$T/m1" "$T/m1.copy" -o "$T/mm"

# [15] stats on a catalogue whose every seed failed: tables, exit 0.
cp "$T/m1" "$T/allfail"
sqlite3 "$T/allfail" "INSERT INTO failures SELECT gamma, seed, 'planted' FROM hits; DELETE FROM hits; DELETE FROM packings"
expect_out 0 "" stats "$T/allfail" --out "$T/af" --no-plot

# [17] parsing: the same rule on both sides of a separator; a value finer than storage refused.
for s in " 1/2" "+1/2" "1/2 " "1 /2"; do expect_out 2 "shard" enumerate --n 6 --gamma 0.1 --seeds 0:2 -c "$T/sh" --shard "$s"; done
expect_out 2 "empty item" enumerate --n 6 --gamma 0.1, --seeds 0:2 -c "$T/sh"
expect_out 2 "empty item" enumerate --n 6 --gamma ,0.1 --seeds 0:2 -c "$T/sh"
expect_out 2 "5e-13' has more than 12 decimals" enumerate --n 6 --gamma 5e-13,0 --seeds 0:2 -c "$T/sh"
[ ! -e "$T/sh" ] || { echo "FAIL: a refused enumerate created its catalogue"; fail=1; }

# [19] theory refuses a status an ensemble does not write, and a certified row without phi_J.
for edit in 's/,certified,/,bogus,/' 's/,certified,[^,]*,/,certified,nan,/'; do
  rm -rf "$T/e2" && cp -r "$T/ens" "$T/e2"
  sed -i "3$edit" "$T/e2/p1.csv"  # line 1: the run's params, 2: the header
  expect_out 2 "p1.csv' data row 1" theory "$T/e2" --out "$T/th" --no-plot
done

# [4] Impossible meta values are refused by every reader and writer (exit 2, naming the field);
# check fails on them (exit 1).
for kv in "N:7" "N:abc" "dim:5"; do
  cp "$T/c6.copy" "$T/meta"
  sqlite3 "$T/meta" "UPDATE meta SET value = '${kv#*:}' WHERE key = '${kv%%:*}'"
  for cmd in "stats $T/meta --out $T/ms --no-plot" "export $T/meta -o $T/m.jsonl" "families $T/meta --out $T/mf --no-plot" \
             "trace $T/meta -q" "enumerate --n 6 --gamma 0 --seeds 0:2 -c $T/meta -q"; do
    # shellcheck disable=SC2086
    expect_out 2 "meta.${kv%%:*}" $cmd
  done
  expect_out 1 "meta.${kv%%:*}" check "$T/meta"
done

# [13] One catalogue, one set of continuation params: a trace or explore with others is
# refused (exit 2, naming the field), the families left as they were.
expect_out 2 "max_step = 0.01, now 0.005" trace "$C" --max-step 0.005 -q
expect_out 2 "gamma_span = 1.0, now 0.5" explore "$C" --gamma-span 0.5 -q
same_bytes "a refused trace with other params" "$C" "$T/c6.copy"

# [9] [14] Malformed plan items are bad input naming the line (exit 2), never exit 5 or a
# results file; a header N the items do not have is refused too.
cp "$C8" "$T/c8p" && rm -f "$T/c8p.lock"
sqlite3 "$T/c8p" "DELETE FROM family_points; DELETE FROM family_keys; DELETE FROM family_links; \
DELETE FROM family_snapshots; DELETE FROM family_members; DELETE FROM families; DELETE FROM explored_vertices"
expect_out 0 "plan written" explore "$T/c8p" --plan "$T/plan.jsonl" -q
[ -s "$T/plan.jsonl" ] || { echo "FAIL: no plan written"; fail=1; }
plan_edit() {  # plan_edit LABEL PYTHON-EXPRESSION-ON-item "pattern"
  /usr/bin/python3 - "$T/plan.jsonl" "$T/bad.jsonl" "$2" <<'PY'
import json, sys
src, dst, expr = sys.argv[1:]
lines = open(src).read().splitlines()
head, items = json.loads(lines[0]), [json.loads(l) for l in lines[1:]]
item = items[0]
exec(expr)
items[0] = item
open(dst, "w").write("\n".join([json.dumps(head)] + [json.dumps(i) for i in items]) + "\n")
PY
  rm -f "$T/res.sqlite"
  expect_out 2 "$3" explore-work "$T/bad.jsonl" --shard 1/1 --out "$T/res.sqlite" -q
  [ ! -e "$T/res.sqlite" ] || { echo "FAIL: $1: a refused explore-work left '$T/res.sqlite'"; fail=1; }
}
plan_edit "vertex not JSON" "item = {'kind': 'continuations', 'input': {'vertex': '{not json'}}" "line 2"
plan_edit "vertex missing" "item = {'kind': 'continuations', 'input': {}}" "line 2"
plan_edit "input a number" "item = {'kind': 'trace', 'input': 5}" "line 2"
/usr/bin/python3 - "$T/plan.jsonl" "$T/bad.jsonl" <<'PY'
import json, sys
lines = open(sys.argv[1]).read().splitlines()
head = json.loads(lines[0]); head["N"] = 6
open(sys.argv[2], "w").write("\n".join([json.dumps(head)] + lines[1:]) + "\n")
PY
expect_out 2 "the header says dim = 2, N = 6" explore-work "$T/bad.jsonl" --shard 1/1 --out "$T/res.sqlite" -q
expect_out 0 "" explore-work "$T/plan.jsonl" --shard 1/1 --out "$T/res.sqlite" -q
cp "$T/plan.jsonl" "$T/plan.keep"  # explore --plan removes a stale plan before it runs
sqlite3 "$T/res.sqlite" "UPDATE explore_results SET continuations = 'garbage' WHERE continuations IS NOT NULL"
expect_out 2 "continuations is not a list" explore "$T/c8p" --plan "$T/plan.jsonl" --results "$T/res.sqlite" -q

# [18] --plan a link: the plan it names is replaced, the link kept.
ln -s plan.keep "$T/plink"
expect_out 0 "plan written" explore "$T/c8p" --plan "$T/plink" -q
[ -L "$T/plink" ] && [ -s "$T/plan.keep" ] || { echo "FAIL: explore --plan LINK replaced the link"; fail=1; }

# [9] A catalogue path that is not UTF-8 (a file name need not be): the JSON that names it
# (summary.json, run rows) says so with U+FFFD, never exit 5.
B="$T/bad"$'\xff'".sqlite"
cp "$T/c6.copy" "$B"
expect_out 0 "" stats "$B" --out "$T/bs" --no-plot
expect_out 0 "" paths "$B" --out "$T/bp" -q
expect_out 0 "" merge "$B" -o "$T/bm.sqlite"
expect_out 0 "" trace "$B" --shard 1/2 --out "$T/bsh.sqlite" -q
grep -q "bad"$'\xef\xbf\xbd'".sqlite" "$T/bs/summary.json" || { echo "FAIL: summary.json does not name the catalogue"; fail=1; }

# [11] [10] A full disk leaves nothing behind: no plan temporary, no 0-byte catalogue, no empty
# results file, no part of a directory output (needs mount permission, else skipped).
mkdir "$T/small"
if mount -t tmpfs -o size=256k tmpfs "$T/small" 2>/dev/null; then  # ~150 KiB free after the fill below
  trap 'umount "$T/small" 2>/dev/null; rm -rf "$T"' EXIT
  dd if=/dev/zero of="$T/small/fill" bs=1k count=236 2>/dev/null  # ~20 KiB left: some tables fit
  expect_out 4 "write failed\|disk full\|No space" stats "$C" --out "$T/small/s" --no-plot
  expect_out 4 "write failed\|disk full\|No space" explore "$T/c8p" --plan "$T/small/p.jsonl" -q
  dd if=/dev/zero of="$T/small/fill2" bs=1k count=64 2>/dev/null  # now full
  expect_out 4 "full\|No space\|I/O" enumerate --n 6 --gamma 0.1 --seeds 0:10 -c "$T/small/new.sqlite" -q
  expect_out 4 "full\|No space\|I/O" trace "$C8" --shard 1/2 --out "$T/small/sh.sqlite" -q
  expect_out 4 "full\|No space\|I/O" explore-work "$T/plan.keep" --shard 1/1 --out "$T/small/r.sqlite" -q
  # room for the results file's schema (~90 KiB) but not for its first commit
  rm -f "$T/small/fill" "$T/small/fill2"
  dd if=/dev/zero of="$T/small/fill" bs=1k count=100 2>/dev/null
  expect_out 4 "full\|No space\|I/O" explore-work "$T/plan.keep" --shard 1/1 --out "$T/small/r.sqlite" -q
  left=$(find "$T/small" ! -name 'fill*' ! -path "$T/small" ! -path "$T/small/s")
  [ -z "$left" ] && [ -z "$(ls -A "$T/small/s" 2>/dev/null)" ] || { echo "FAIL: a full disk left: $left $(ls -A "$T/small/s")"; fail=1; }
  umount "$T/small"
else
  echo "skipped: cannot mount a tmpfs here (full-disk cases)"
fi

[ $fail -eq 0 ] && echo "cli_fault_graph: all cases passed"
exit $fail
