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

[ $fail -eq 0 ] && echo "fault script: all cases hold"
exit $fail
