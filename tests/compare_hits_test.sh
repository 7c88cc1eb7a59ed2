#!/usr/bin/env bash
# shellcheck disable=SC2015  # "cond && check || fail": fail runs when either fails, as meant
# bench/compare_hits.py, the chi-square of two catalogues' hit frequencies: two halves of one
# protocol are indistinguishable (exit 0), a coarser compression step is not (exit 1, the
# N = 6 basin statistics depend on dphi0: results/bench/protocol1_sensitivity.txt), and a
# file that is not a catalogue is refused by name (exit 2). The p-values are from a permutation of
# whole seeds with a fixed generator: the verdicts are deterministic.
set -u
J="$1"
C="$(dirname "$0")/../bench/compare_hits.py"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
"$J" enumerate --n 6 --gamma 0.1,0.3 --seeds 0:3000 -c "$T/a.sqlite" -q 2>/dev/null || { echo "FAIL: enumerate a"; fail=1; }
"$J" enumerate --n 6 --gamma 0.1,0.3 --seeds 3000:6000 -c "$T/b.sqlite" -q --protocol '{"dphi0": 0.01}' 2>/dev/null ||
  { echo "FAIL: enumerate b"; fail=1; }
out=$(/usr/bin/python3 "$C" "$T/a.sqlite" "$T/a.sqlite" --a-seeds 0:1500 --b-seeds 1500:3000); rc=$?
echo "$out" | tail -1
[ $rc -eq 0 ] && grep -q "indistinguishable" <<<"$out" || { echo "FAIL: halves of one protocol: rc=$rc"; fail=1; }
out=$(/usr/bin/python3 "$C" "$T/a.sqlite" "$T/b.sqlite"); rc=$?
echo "$out" | tail -1
[ $rc -eq 1 ] && grep -q " distinguishable" <<<"$out" || { echo "FAIL: dphi0 0.001 vs 0.01: rc=$rc"; fail=1; }
# Bad input is exit 2 (1 means "distinguishable"), naming what is wrong.
echo "not sqlite" > "$T/x.sqlite"
out=$(/usr/bin/python3 "$C" "$T/a.sqlite" "$T/x.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "x.sqlite' is not a jamfam catalogue" <<<"$out" || { echo "FAIL: not a catalogue: rc=$rc $out"; fail=1; }
out=$(/usr/bin/python3 "$C" "$T/a.sqlite" "$T/a.sqlite" --a-seeds 5:1 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "a-seeds must have 0 <= lo < hi" <<<"$out" || { echo "FAIL: bad seed range: rc=$rc $out"; fail=1; }
out=$(/usr/bin/python3 "$C" "$T/a.sqlite" "$T/a.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "share 3000 seeds" <<<"$out" || { echo "FAIL: shared seeds: rc=$rc $out"; fail=1; }
[ $fail -eq 0 ] && echo "compare_hits: all cases hold"
exit $fail
