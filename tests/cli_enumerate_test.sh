#!/usr/bin/env bash
# End-to-end: enumerate killed with SIGKILL mid-run and resumed ends with exactly the
# catalogue of an uninterrupted run; shards merged equal one run; bad catalogues refused
# without modification; stats and export run.
set -u
J="$1"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
say() { echo "FAIL: $*"; fail=1; }
dump() {  # the catalogue's content, independent of row ids and run history
  sqlite3 "$1" "SELECT 'P', printf('%.17g', gamma), network_key, printf('%.17g', phi), first_seed, flagged, record FROM packings ORDER BY 2, 3, 4;
                SELECT 'H', printf('%.17g', h.gamma), h.seed, p.network_key, printf('%.17g', p.phi) FROM hits h JOIN packings p USING(packing_id) ORDER BY 2, 3;
                SELECT 'F', printf('%.17g', gamma), seed, reason FROM failures ORDER BY 2, 3;"
}
ARGS=(--n 16 --gamma 0.1,0.3 --seeds 0:800 --threads 2 -q)

"$J" enumerate "${ARGS[@]}" -c "$T/full.sqlite" || say "uninterrupted enumerate"
# Kill -9 at two moments, then resume with the same command. Each kill must land mid-run
# (some results committed, not all), and the last run must skip exactly what the two
# killed runs committed: a resume, not a rerun from scratch.
done_in() { sqlite3 "$1" "SELECT (SELECT COUNT(*) FROM hits) + (SELECT COUNT(*) FROM failures)" 2>/dev/null || echo 0; }
# Kill once more than $1 results are committed. Polling rather than a fixed sleep: under
# the sanitizer build on a loaded 2-core machine a run can commit nothing in 1.5 s.
kill_after() {
  "$J" enumerate "${ARGS[@]}" -c "$T/killed.sqlite" & pid=$!
  for _ in $(seq 1 1200); do
    sleep 0.05
    [ -s "$T/killed.sqlite" ] && [ "$(done_in "$T/killed.sqlite")" -gt "$1" ] && break
  done
  kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
}
kill_after 0
n_partial=$(done_in "$T/killed.sqlite")
kill_after "$n_partial"
n_second=$(done_in "$T/killed.sqlite")
out=$("$J" enumerate "${ARGS[@]}" -c "$T/killed.sqlite" 2>&1) || say "resumed enumerate"
[ "$(dump "$T/full.sqlite")" == "$(dump "$T/killed.sqlite")" ] || say "killed + resumed catalogue differs from an uninterrupted run"
[ "$n_partial" -gt 0 ] && [ "$n_partial" -lt 1600 ] || say "the first kill left $n_partial of 1600 results: not a mid-run kill, resume untested"
[ "$n_second" -gt "$n_partial" ] && [ "$n_second" -lt 1600 ] || say "the second kill left $n_second (first $n_partial) of 1600: not a mid-run kill"
grep -q "($n_second already in the catalogue)" <<<"$out" || say "the resumed run did not skip the $n_second committed results: $out"
interrupted=$(sqlite3 "$T/killed.sqlite" "SELECT COUNT(*) FROM runs WHERE ended IS NULL")
[ "$interrupted" -ge 1 ] || say "interrupted runs should stay recorded with ended = NULL"

# Shards via the CLI, merged.
for k in 1 2 3; do "$J" enumerate "${ARGS[@]}" --shard $k/3 -c "$T/s$k.sqlite" || say "shard $k"; done
"$J" merge "$T/s1.sqlite" "$T/s2.sqlite" "$T/s3.sqlite" -o "$T/merged.sqlite" 2>/dev/null || say "merge"
[ "$(dump "$T/full.sqlite")" == "$(dump "$T/merged.sqlite")" ] || say "merged shards differ from one run"

# Refusals leave files untouched.
cp "$T/full.sqlite" "$T/other.sqlite"
before=$(sha256sum "$T/other.sqlite")
out=$("$J" enumerate --n 6 --gamma 0.1 --seeds 0:2 -q -c "$T/other.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "N = 16" <<<"$out" || say "other N: rc=$rc $out"
[ "$before" == "$(sha256sum "$T/other.sqlite")" ] || say "catalogue modified by a refused run"
echo "not a database" > "$T/text.sqlite"
out=$("$J" stats "$T/text.sqlite" --out "$T/st" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -qi "not a jamfam catalogue" <<<"$out" || say "non-SQLite file: rc=$rc $out"
[ "$(cat "$T/text.sqlite")" == "not a database" ] || say "non-SQLite file was modified"
sqlite3 "$T/other.sqlite" "UPDATE meta SET value='7' WHERE key='schema_version'"
out=$("$J" enumerate "${ARGS[@]}" -c "$T/other.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "newer" <<<"$out" || say "newer schema: rc=$rc $out"
out=$("$J" enumerate --n 6 --gamma 0.1 --seeds 5:2 -q -c "$T/x.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "seeds" <<<"$out" || say "bad seed range: rc=$rc $out"
out=$("$J" enumerate --n 6 --gamma=-0.05,0.95 --seeds 0:2 -q -c "$T/x.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "same cell" <<<"$out" || say "gammas equal modulo 1: rc=$rc $out"
out=$("$J" enumerate "${ARGS[@]/0.1,0.3/1.1}" -c "$T/full.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "holds gamma = 0.1" <<<"$out" || say "a gamma one period from a catalogued one: rc=$rc $out"
out=$("$J" enumerate --n 6 --gamma 0:1:0 --seeds 0:2 -q -c "$T/x.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "step" <<<"$out" || say "bad grid: rc=$rc $out"
out=$("$J" enumerate --n 6 --gamma 0.1 --seeds 0:2 --shard 4/3 -q -c "$T/x.sqlite" 2>&1); rc=$?
[ $rc -eq 2 ] && grep -q "shard" <<<"$out" || say "bad shard: rc=$rc $out"

# Read-only commands leave the catalogue file untouched.
h0=$(sha256sum < "$T/full.sqlite")
"$J" stats "$T/full.sqlite" --out "$T/stats0" --no-plot 2>/dev/null || say "stats (read-only)"
"$J" export "$T/full.sqlite" --format csv -o "$T/e0.csv" 2>/dev/null || say "export (read-only)"
[ "$h0" == "$(sha256sum < "$T/full.sqlite")" ] || say "stats/export modified the catalogue"

# Stats and exports.
# The mirror check pairs gamma with -gamma: N = 6 at +-0.1 has partners (36 of 42 matched
# with 300 seeds each, measured); phi_J of a matched pair agrees to round-off.
"$J" enumerate --n 6 --gamma=-0.1,0.1 --seeds 0:300 -q -c "$T/mir.sqlite" 2>/dev/null || say "enumerate +-0.1"
"$J" stats "$T/mir.sqlite" --out "$T/mstats" --no-plot 2>/dev/null || say "stats +-0.1"
awk -F, 'NR > 1 { n++; if ($5 < 1 || $5 > $3 || $7 > 1e-12) bad++ } END { exit !(n == 2 && bad == 0) }' \
  "$T/mstats/mirror.csv" || say "mirror.csv: expected 2 pairs with matched packings and |dphi| <= 1e-12: $(cat "$T/mstats/mirror.csv")"
"$J" stats "$T/full.sqlite" --out "$T/stats" 2>/dev/null || say "stats"
for f in saturation completeness hits phi_hist points gamma_independence mirror; do
  [ -s "$T/stats/$f.csv" ] || say "stats: $f.csv missing"
done
for f in saturation completeness hit_frequencies p_phi density phi_gamma; do
  [ -s "$T/stats/$f.png" ] && [ -s "$T/stats/$f.svg" ] || say "stats: figure $f missing"
done
"$J" export "$T/full.sqlite" --format jsonl --gamma 0.1 -o "$T/e.jsonl" 2>/dev/null || say "export jsonl"
"$J" check "$T/e.jsonl" >/dev/null || say "exported records do not pass check"
"$J" export "$T/full.sqlite" --format csv -o "$T/e.csv" 2>/dev/null || say "export csv"
[ "$(($(wc -l < "$T/e.csv") - 1))" -eq "$(sqlite3 "$T/full.sqlite" 'SELECT COUNT(*) FROM packings')" ] || say "csv row count"
"$J" export "$T/full.sqlite" --format xyz --gamma 0.3 -o "$T/e.xyz" 2>/dev/null || say "export xyz"
head -2 "$T/e.xyz" | tail -1 | grep -Eq 'Lattice="1 0 0 0\.(3 |2999)' || say "xyz lattice line"
# Tracing while an enumerate runs, then once more after it, gives the families of one trace
# of the finished catalogue (issue 15: identity modulo the period, idempotent tracing). The
# seeds straddle gamma = 0 (0.98 = -0.02) so families cross the reduction boundary. Ends
# agree to ~1e-12 whichever packing seeded them; 7 digits compare them.
fams() { sqlite3 "$1" "SELECT network_key, printf('%.7f', gamma_min), printf('%.7f', gamma_max) FROM families ORDER BY 1, 2, 3"; }
FA=(--n 6 --gamma 0,0.02,0.96,0.98 --seeds 0:600 --threads 1 -q)
"$J" enumerate "${FA[@]}" -c "$T/conc.sqlite" & pid=$!
for _ in $(seq 1 600); do sleep 0.05; [ -s "$T/conc.sqlite" ] && [ "$(done_in "$T/conc.sqlite")" -gt 0 ] && break; done
"$J" trace "$T/conc.sqlite" -q 2>/dev/null || say "trace during an enumerate"
running=0; kill -0 $pid 2>/dev/null && running=1
wait $pid || say "the enumerate traced meanwhile"
"$J" trace "$T/conc.sqlite" -q 2>/dev/null || say "second trace"
"$J" enumerate "${FA[@]}" -c "$T/once.sqlite" 2>/dev/null || say "enumerate (one trace)"
"$J" trace "$T/once.sqlite" -q 2>/dev/null || say "one trace"
[ "$(fams "$T/conc.sqlite")" == "$(fams "$T/once.sqlite")" ] ||
  say "trace during an enumerate + trace != one trace: $(diff <(fams "$T/conc.sqlite") <(fams "$T/once.sqlite") | head -5)"
n_members=$(sqlite3 "$T/conc.sqlite" "SELECT COUNT(*) FROM family_members")
[ "$n_members" -eq "$(sqlite3 "$T/conc.sqlite" 'SELECT COUNT(*) FROM packings')" ] || say "not every packing is on a family after the second trace"
echo "concurrent trace: the enumerate was still running after the first trace: $running"

[ $fail -eq 0 ] && echo "cli_enumerate_test: all passed"
exit $fail
