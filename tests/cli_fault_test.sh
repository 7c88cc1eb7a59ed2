#!/usr/bin/env bash
# Fault script (issue 14): output policy cases. Each line reproduces a case the issue lists
# and pins how jamfam must behave; a case that needs something this machine lacks is skipped
# with a printed reason.
set -u
J="$1"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
expect() {  # expect CODE "pattern" args...   (stderr must match the pattern)
  local want="$1" pat="$2"; shift 2
  local out rc
  out=$("$J" "$@" 2>&1 >/dev/null); rc=$?
  if [ $rc -ne "$want" ] || ! grep -qi -- "$pat" <<<"$out"; then
    echo "FAIL: jamfam $* -> rc=$rc, stderr: $out (wanted exit $want and /$pat/)"; fail=1
  fi
}
no_leftovers() {  # no temporary (hidden) file left in $T
  if ls -A "$T" | grep -q '^\.'; then echo "FAIL: leftover after $1: $(ls -A "$T")"; fail=1; fi
}
"$J" jam --n 6 --gamma 0.1 --seed 0 --count 3 -q -o "$T/a.jsonl" 2>/dev/null || { echo "FAIL: jam"; fail=1; }
"$J" enumerate --n 6 --gamma 0.1,0.2 --seeds 0:100 -c "$T/c.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate"; fail=1; }
"$J" trace "$T/c.sqlite" -q 2>/dev/null || { echo "FAIL: trace"; fail=1; }
"$J" ensemble --n 6 --seeds 0:10 --gamma 0 --out "$T/ens" 2>/dev/null || { echo "FAIL: ensemble"; fail=1; }

# Write errors on standard output are exit 4, not an abort (134) and not 0.
if [ -w /dev/full ]; then
  for cmd in "jam --n 6 --gamma 0.1 --seed 0 -q" "check $T/a.jsonl" "relax $T/a.jsonl" \
             "shear --n 6 --phi 0.7 --seed 0 --count 6"; do
    # shellcheck disable=SC2086
    "$J" $cmd > /dev/full 2>"$T/err.txt"; rc=$?
    [ $rc -eq 4 ] && grep -qi "write failed" "$T/err.txt" || { echo "FAIL: $cmd > /dev/full -> rc=$rc: $(cat "$T/err.txt")"; fail=1; }
  done
  rm -f "$T/err.txt"
else
  echo "skipped: /dev/full is not writable here (stdout write-error cases)"
fi

# -o never replaces what is not a regular file; the device or FIFO is left as it was.
# (A device node of our own, never /dev/null: a regression must not break the machine.)
if mknod "$T/mynull" c 1 3 2>/dev/null; then
  expect 4 "not a regular file" jam --n 6 --gamma 0.1 --seed 0 -q -o "$T/mynull"
  [ -c "$T/mynull" ] || { echo "FAIL: the device node was replaced by a file"; fail=1; }
  rm -f "$T/mynull"
else
  echo "skipped: mknod not permitted here (device as -o)"
fi
mkfifo "$T/fifo"
expect 4 "not a regular file" jam --n 6 --gamma 0.1 --seed 0 -q -o "$T/fifo"
expect 4 "not a regular file" relax "$T/a.jsonl" -o "$T/fifo"
[ -p "$T/fifo" ] || { echo "FAIL: the FIFO was replaced"; fail=1; }
rm -f "$T/fifo"
mkdir "$T/dir"
expect 4 "not a regular file" jam --n 6 --gamma 0.1 --seed 0 -q -o "$T/dir"
rmdir "$T/dir"
expect 4 "does not exist" jam --n 6 --gamma 0.1 --seed 0 -q -o "$T/missing/a.jsonl"
no_leftovers "refused outputs"

# An output that is its own input is refused before anything is written.
cp "$T/a.jsonl" "$T/keep.jsonl"
expect 2 "is the input" relax "$T/a.jsonl" -o "$T/a.jsonl"
cmp -s "$T/a.jsonl" "$T/keep.jsonl" || { echo "FAIL: relax overwrote its input"; fail=1; }
ln -s a.jsonl "$T/alias.jsonl"
expect 2 "is the input" relax "$T/alias.jsonl" -o "$T/a.jsonl"

# A symlink as -o is followed: the file it names is replaced, the link stays a link.
"$J" jam --n 6 --gamma 0.2 --seed 1 -q -o "$T/alias.jsonl" 2>/dev/null || { echo "FAIL: jam -o symlink"; fail=1; }
[ -L "$T/alias.jsonl" ] || { echo "FAIL: the symlink was replaced by a file"; fail=1; }
[ "$(wc -l < "$T/a.jsonl")" -eq 1 ] || { echo "FAIL: the symlink's target was not written"; fail=1; }
no_leftovers "symlink output"

# -o - is standard output.
[ "$("$J" jam --n 6 --gamma 0.1 --seed 0 -q -o - 2>/dev/null | wc -l)" -eq 1 ] || { echo "FAIL: -o - is not stdout"; fail=1; }
[ ! -e "$T/-" ] && [ ! -e ./- ] || { echo "FAIL: -o - made a file named '-'"; fail=1; }

# A full disk: every writer exits 4 naming the file and leaves no partial or temporary file
# (a 64 KiB tmpfs filled to ~2 KiB; needs mount permission, else skipped).
mkdir "$T/small"
if mount -t tmpfs -o size=64k tmpfs "$T/small" 2>/dev/null; then
  trap 'umount "$T/small" 2>/dev/null; rm -rf "$T"' EXIT
  dd if=/dev/zero of="$T/small/fill" bs=1k count=62 2>/dev/null
  expect 4 "write failed\|disk full\|No space" jam --n 6 --gamma 0.1 --seed 0 --count 40 -q -o "$T/small/a.jsonl"
  expect 4 "write failed\|disk full\|No space" stats "$T/c.sqlite" --out "$T/small/s" --no-plot
  expect 4 "write failed\|disk full\|No space" families "$T/c.sqlite" --out "$T/small/f" --no-plot
  expect 4 "write failed\|disk full\|No space" theory "$T/ens" --out "$T/small/t" --no-plot
  left=$(find "$T/small" -type f ! -name fill)
  [ -z "$left" ] || { echo "FAIL: a full disk left files behind: $left"; fail=1; }
  # Resumable writers keep what they committed, and stop with exit 4 (they aborted with 134).
  expect 4 "full\|No space\|I/O" enumerate --n 16 --gamma 0.1 --seeds 0:400 -c "$T/small/c.sqlite" -q
  expect 4 "full\|No space\|I/O\|write" ensemble --n 16 --seeds 0:400 --gamma 0 --out "$T/small/ens"
  umount "$T/small"
else
  echo "skipped: cannot mount a tmpfs here (full-disk cases)"
fi

# Input bounds: one --threads rule (omit for all cores; 0 refused), empty values refused,
# -0 stored as 0, the largest seed 2^63 - 1 usable.
expect 2 "threads must be in" jam --n 6 --gamma 0.1 --seed 0 --threads 0
expect 2 "threads must be in" enumerate --n 6 --gamma 0.1 --seeds 0:2 -c "$T/c.sqlite" --threads 0
expect 2 "empty value" jam --n 6 --gamma "" --seed 0
expect 2 "empty value" enumerate --n 6 --gamma 0.1 --seeds 0:2 -c ""
"$J" jam --n 6 --gamma -0 --seed 0 -q 2>/dev/null | grep -q '"gamma":0.0,' || { echo "FAIL: --gamma -0 not stored as 0"; fail=1; }
"$J" jam --n 6 --gamma 0.1 --seed 9223372036854775807 --count 1 -q >/dev/null 2>&1
rc=$?; [ $rc -eq 0 ] || [ $rc -eq 3 ] || { echo "FAIL: the largest seed is refused (rc=$rc)"; fail=1; }
expect 2 "overflows" jam --n 6 --gamma 0.1 --seed 9223372036854775807 --count 2

# Seed ranges that would exhaust memory are refused at once (they died of bad_alloc, or grew
# ~60 MB/s writing nothing).
expect 2 "must be <= 1e7" enumerate --n 6 --gamma 0.1 --seeds 0:100000000000 -c "$T/big.sqlite"
expect 2 "must be <= 1e7" ensemble --n 6 --seeds 0:9223372036854775807 --gamma 0 --out "$T/bigens"
[ ! -e "$T/big.sqlite" ] || { echo "FAIL: a refused enumerate created its catalogue"; fail=1; }

# An output directory that is an existing file is an I/O error (exit 4), not "internal" (5).
touch "$T/plainfile"
expect 4 "I/O error" stats "$T/c.sqlite" --out "$T/plainfile" --no-plot
expect 4 "I/O error" families "$T/c.sqlite" --out "$T/plainfile" --no-plot

# Options that were silently ignored or clamped are refused.
for v in nan 0 -0.01 inf; do expect 2 "max-step" trace "$T/c.sqlite" --max-step "$v"; done
for v in 0 -1 1000000; do expect 2 "phi-bins" stats "$T/c.sqlite" --out "$T/st" --no-plot --phi-bins "$v"; done

# ---- Catalogues ----
# shellcheck source=tests/cli_expect.sh
. "$(dirname "$0")/cli_expect.sh"  # expect_out (the pattern in stdout or stderr), same_bytes
expect_out 0 "46/46\|/.* re-derived" check "$T/c.sqlite"
expect_out 0 "3/3 re-derived" check "$T/c.sqlite" --sample 3
expect 2 "sample must be" check "$T/c.sqlite" --sample 0

# A damaged file (pages in the middle overwritten): exit 4 naming it, never an abort; check: exit 1.
cp "$T/c.sqlite" "$T/d.sqlite"
pages=$(( $(stat -c %s "$T/d.sqlite") / 4096 ))
for p in $(seq 2 $((pages - 2))); do
  dd if=/dev/urandom of="$T/d.sqlite" bs=4096 seek="$p" count=1 conv=notrunc 2>/dev/null
done
cp "$T/d.sqlite" "$T/d.copy"
expect 4 "damaged" enumerate --n 6 --gamma 0.1 --seeds 0:120 -c "$T/d.sqlite" -q
for cmd in "stats $T/d.sqlite --out $T/ds --no-plot" "export $T/d.sqlite -o $T/d.jsonl" "trace $T/d.sqlite -q" \
           "families $T/d.sqlite --out $T/df --no-plot" "merge $T/d.sqlite -o $T/dm.sqlite"; do
  # shellcheck disable=SC2086
  expect 4 "damaged" $cmd
done
expect_out 1 "damaged" check "$T/d.sqlite"
[ ! -e "$T/dm.sqlite" ] && [ ! -e "$T/d.jsonl" ] || { echo "FAIL: a refused merge/export left an output"; fail=1; }

# A record row that is not JSON inside a good file: export and stats exit 4, check says which.
cp "$T/c.sqlite" "$T/r.sqlite"
"$J" enumerate --n 6 --gamma 0.1 --seeds 0:100 -c "$T/r.sqlite" -q 2>/dev/null  # checkpointed, no -wal
if command -v sqlite3 >/dev/null; then
  sqlite3 "$T/r.sqlite" "UPDATE packings SET record = substr(record, 1, 40) WHERE packing_id = 3"
  expect 4 "damaged: the record of packing 3" export "$T/r.sqlite" -o "$T/r.jsonl"
  expect_out 1 "record of packing 3" check "$T/r.sqlite"
  [ ! -e "$T/r.jsonl" ] || { echo "FAIL: export wrote invalid JSON Lines"; fail=1; }
  expect 4 "damaged" merge "$T/c.sqlite" "$T/r.sqlite" -o "$T/new.sqlite"  # fails after the first input
  [ ! -e "$T/new.sqlite" ] || { echo "FAIL: a merge that failed part-way left an output"; fail=1; }
else
  echo "skipped: no sqlite3 shell (damaged-row cases)"
fi

# Read-only media: readers work, writers say so (exit 4) and leave the file as it was.
mkdir "$T/ro"
if mount -t tmpfs -o size=4m tmpfs "$T/ro" 2>/dev/null; then
  trap 'umount "$T/ro" 2>/dev/null; rm -rf "$T"' EXIT
  cp "$T/c.sqlite" "$T/ro/"
  mount -o remount,ro "$T/ro"
  expect 0 "" stats "$T/ro/c.sqlite" --out "$T/ros" --no-plot
  expect 0 "" export "$T/ro/c.sqlite" -o "$T/ro.jsonl"
  expect 0 "" families "$T/ro/c.sqlite" --out "$T/rof" --no-plot
  expect 0 "" merge "$T/ro/c.sqlite" -o "$T/rom.sqlite"
  expect_out 0 "integrity ok" check "$T/ro/c.sqlite" --sample 2
  expect 4 "cannot be written" enumerate --n 6 --gamma 0.1 --seeds 0:120 -c "$T/ro/c.sqlite" -q
  expect 4 "cannot be written" trace "$T/ro/c.sqlite" -q
  umount "$T/ro"
else
  echo "skipped: cannot mount a tmpfs here (read-only media cases)"
fi

# Creation is race-free: four enumerates creating one new file at once all succeed, and the
# catalogue is the one a single run makes.
for k in 0 1 2 3; do
  "$J" enumerate --n 6 --gamma 0.1 --seeds $((k * 25)):$((k * 25 + 25)) -c "$T/race.sqlite" -q --threads 1 \
    2>"$T/race$k.err" &
done
rc_all=0; for k in 0 1 2 3; do wait %$((k + 1)) || rc_all=1; done
[ $rc_all -eq 0 ] || { echo "FAIL: concurrent creation: $(cat "$T"/race*.err)"; fail=1; }
"$J" enumerate --n 6 --gamma 0.1 --seeds 0:100 -c "$T/solo.sqlite" -q --threads 1 2>/dev/null
"$J" export "$T/race.sqlite" --format csv -o "$T/race.csv" 2>/dev/null
"$J" export "$T/solo.sqlite" --format csv -o "$T/solo.csv" 2>/dev/null
"$J" export "$T/c.sqlite" --format csv --gamma 0.1 -o "$T/c01.csv" 2>/dev/null
cmp -s "$T/race.csv" "$T/solo.csv" || { echo "FAIL: concurrent creators made another catalogue"; fail=1; }
rm -f "$T"/race*.err

# Packing numbers do not depend on threads, shards or restarts: exports and hits.csv identical.
"$J" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:60 -c "$T/t1.sqlite" -q --threads 1 2>/dev/null
"$J" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:60 -c "$T/t2.sqlite" -q --threads 2 2>/dev/null
"$J" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:60 --shard 2/2 -c "$T/s2.sqlite" -q 2>/dev/null
"$J" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:20 -c "$T/s1.sqlite" -q 2>/dev/null  # a restart
"$J" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:60 --shard 1/2 -c "$T/s1.sqlite" -q 2>/dev/null
"$J" merge "$T/s2.sqlite" "$T/s1.sqlite" -o "$T/sm.sqlite" 2>/dev/null
for c in t1 t2 sm; do
  "$J" export "$T/$c.sqlite" --format csv -o "$T/$c.csv" 2>/dev/null
  "$J" stats "$T/$c.sqlite" --out "$T/st_$c" --no-plot >/dev/null 2>&1
done
for c in t2 sm; do
  cmp -s "$T/t1.csv" "$T/$c.csv" || { echo "FAIL: export --format csv differs for $c"; fail=1; }
  cmp -s "$T/st_t1/hits.csv" "$T/st_$c/hits.csv" || { echo "FAIL: hits.csv differs for $c"; fail=1; }
done

# Merge: idempotent, all or nothing, messages that name the difference.
cp "$T/sm.sqlite" "$T/sm.before"
"$J" merge "$T/s1.sqlite" "$T/s2.sqlite" -o "$T/sm.sqlite" 2>/dev/null || { echo "FAIL: merge again"; fail=1; }
"$J" export "$T/sm.sqlite" --format csv -o "$T/sm2.csv" 2>/dev/null
cmp -s "$T/sm.csv" "$T/sm2.csv" || { echo "FAIL: merging again changed the catalogue"; fail=1; }
if command -v sqlite3 >/dev/null; then
  [ "$(sqlite3 "$T/sm.sqlite" 'SELECT COUNT(*) FROM runs')" -eq 3 ] || { echo "FAIL: merging again added runs"; fail=1; }
fi
expect 4 "damaged" merge "$T/c.sqlite" "$T/d.copy" -o "$T/new.sqlite"
[ ! -e "$T/new.sqlite" ] || { echo "FAIL: a failed merge left an output"; fail=1; }
"$J" enumerate --dim 3 --n 8 --gamma 0 --seeds 0:2 -c "$T/c3.sqlite" -q 2>/dev/null
expect 2 "holds dim = 3, N = 8" merge "$T/c3.sqlite" "$T/s1.sqlite" -o "$T/mixed.sqlite"
no_leftovers "merges"

# Resuming with other protocol params is refused, and the file is left as it was.
cp "$T/t1.sqlite" "$T/t1.copy"
expect 2 "protocol/finish" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:80 -c "$T/t1.sqlite" -q --finish bisection
same_bytes "a refused resume" "$T/t1.sqlite" "$T/t1.copy"
expect 2 "protocol/dphi0 = 0.001, now 0.002" enumerate --n 8 --gamma 0.1,0.2 --seeds 0:80 -c "$T/t1.sqlite" -q --protocol '{"dphi0": 0.002}'
same_bytes "a resume refused for --protocol" "$T/t1.sqlite" "$T/t1.copy"
# --protocol: params over the defaults; bad ones name the field, nothing is created.
expect 2 "unknown field 'dphi'" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"dphi": 0.002}'
expect 2 "protocol.fire: FireParams: n_delay must be >= 0" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"fire": {"n_delay": -1}}'
expect 2 "protocol: not valid JSON" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"dphi0": '
expect 4 "protocol @$T/none.json: not a readable file" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol @"$T/none.json"
expect 4 "protocol @$T: not a readable file" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol @"$T"
expect 2 "file name is missing" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol @
echo '{"dphi0": }' > "$T/bad.json"
expect 2 "protocol @$T/bad.json: not valid JSON" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol @"$T/bad.json"
expect 2 "but --finish is 'fast'" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --finish fast --protocol '{"finish": "bisection"}'
expect 2 "key 'dphi0' appears twice" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"dphi0": 0.002, "dphi0": 0.003}'
expect 2 "out of the range of double" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"dphi0": 1e400}'
expect 2 "protocol: not an object" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '[0.002]'
expect 2 "finish must be 'bisection' or 'fast'" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --finish fast --protocol '{"finish": "Fast"}'
expect 2 "fire.variant: is fixed to" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol '{"fire": {"variant": "FIRE 1.0"}}'
[ ! -e "$T/p.sqlite" ] || { echo "FAIL: a refused --protocol created a catalogue"; fail=1; }
echo '{"dphi0": 0.002}' > "$T/p.json"
"$J" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/p.sqlite" -q --protocol @"$T/p.json" 2>/dev/null || { echo "FAIL: --protocol @file"; fail=1; }
expect 0 "" enumerate --n 6 --gamma 0.1 --seeds 0:8 -c "$T/p.sqlite" -q --protocol '{"dphi0": 0.002}'
expect 0 "" enumerate --n 6 --gamma 0.1 --seeds 0:4 -c "$T/pb.sqlite" -q --finish bisection --protocol '{"finish": "bisection"}'
expect 2 "protocol/dphi0 = 0.002, now 0.001" enumerate --n 6 --gamma 0.1 --seeds 0:8 -c "$T/p.sqlite" -q

# A refused trace leaves the file as it was: not even switched to WAL (header bytes 18-19).
wal_bytes() { od -An -tu1 -j18 -N2 "$1" | tr -s ' '; }
before=$(wal_bytes "$T/sm.sqlite")
expect 2 "max-step" trace "$T/sm.sqlite" --max-step 0
[ "$(wal_bytes "$T/sm.sqlite")" = "$before" ] || { echo "FAIL: a refused trace switched the journal mode"; fail=1; }
expect 0 "trace" families "$T/sm.sqlite" --out "$T/fam_untraced" --no-plot
expect 0 "run .jamfam trace" families "$T/sm.sqlite" --out "$T/fam_untraced" --no-plot

# ---- Records: numbers beyond double, duplicate keys, missing statements, huge lines ----
head -1 "$T/a.jsonl" > "$T/one.jsonl"
sed 's/"positions":\[\[[-0-9.e]*/"positions":[[1e400/' "$T/one.jsonl" > "$T/big.jsonl"
expect_out 1 "out of the range of double" check "$T/big.jsonl"
expect 2 "out of the range of double" relax "$T/big.jsonl" -o "$T/big_r.jsonl"
sed 's/^{/{"N":6,/' "$T/one.jsonl" > "$T/dup.jsonl"
expect_out 1 "'N' appears twice" check "$T/dup.jsonl"
expect 2 "'N' appears twice" relax "$T/dup.jsonl" -o "$T/dup_r.jsonl"
without() {  # without FIELD < record > record without that field (key order kept)
  /usr/bin/python3 -c 'import json,sys; r=json.loads(sys.stdin.read()); r.pop(sys.argv[1]); print(json.dumps(r))' "$1"
}
without provenance < "$T/one.jsonl" > "$T/noprov.jsonl"
expect_out 1 "missing field 'provenance'" check "$T/noprov.jsonl"
without rattlers < "$T/one.jsonl" > "$T/norat.jsonl"
expect_out 1 "missing field 'rattlers'" check "$T/norat.jsonl"
/usr/bin/python3 -c '
import json; N = 30000
print(json.dumps({"format": "jamfam.packing/1", "dim": 2, "N": N, "L": 1.0, "gamma": 0.0, "phi": 0.5,
  "diameters": [1.0] * (N // 2) + [1.4] * (N // 2), "positions": [[k / N, 0.5] for k in range(N)],
  "contacts": [], "rattlers": [], "provenance": {}, "certificate": {}, "network_key": ""}))' > "$T/bigN.jsonl"
expect_out 1 "field 'N' must be in \[1, 1024\]" check "$T/bigN.jsonl"  # was quadratic for 7.5 s
expect 2 "field 'N' must be in \[1, 1024\]" relax "$T/bigN.jsonl" -o "$T/bigN_r.jsonl"
head -c 20000000 /dev/zero | tr '\0' '7' > "$T/huge.jsonl"
out=$("$J" check "$T/huge.jsonl" 2>&1); rc=$?
[ $rc -eq 1 ] && [ ${#out} -lt 2000 ] || { echo "FAIL: a 20 MB line: rc=$rc, ${#out} characters of message"; fail=1; }
out=$("$J" relax "$T/huge.jsonl" -o "$T/huge_r.jsonl" 2>&1); rc=$?
[ $rc -eq 2 ] && [ ${#out} -lt 2000 ] || { echo "FAIL: relax on a 20 MB line: rc=$rc, ${#out} characters"; fail=1; }
rm -f "$T/huge.jsonl"
expect 2 "" relax "$T/big.jsonl" -o "$T/fail_r.jsonl"
[ ! -e "$T/fail_r.jsonl" ] || { echo "FAIL: a failed relax left its output"; fail=1; }
mkdir "$T/outdir"
expect 4 "not a regular file" export "$T/c.sqlite" -o "$T/outdir"
[ -z "$(ls -A "$T/outdir")" ] && ! ls "$T" | grep -q 'outdir.part' || { echo "FAIL: -o DIR left a partial output"; fail=1; }
no_leftovers "refused records"

# theory: what was given, and why not.
expect 2 "is a file" theory "$T/one.jsonl" --out "$T/th" --no-plot
mkdir -p "$T/fake/p1.csv"
expect 2 "is a directory, not an ensemble table" theory "$T/fake" --out "$T/th" --no-plot

[ $fail -eq 0 ] && echo "fault script: all cases hold"
exit $fail
