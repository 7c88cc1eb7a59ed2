#!/usr/bin/env bash
# End to end: `jamfam walk` at N = 6, gamma = 0. The closure is the exact set's 68 packings
# (results/graph/exact); the walk stores those the seeds missed (no hits), a rerun stores none,
# 1 and 2 threads store the same rows, a walk killed with SIGKILL stores nothing and its rerun
# is the whole walk; export and check see the walk packings; bad input is refused.
# Needs the sqlite3 shell (scripts/install-deps.sh installs it).
set -u
J="$1"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail=0
# shellcheck source=tests/cli_expect.sh
. "$(dirname "$0")/cli_expect.sh"  # expect_out CODE PATTERN ARGS..., same_bytes LABEL FILE COPY
q() { sqlite3 "$1" "$2"; }
rows() { q "$1" "SELECT gamma, network_key, printf('%.15f', phi) FROM walk_packings ORDER BY walk_packing_id"; }

"$J" enumerate --n 6 --gamma 0 --seeds 0:30 -c "$T/c" -q 2>/dev/null || { echo "FAIL: enumerate"; fail=1; }
cp "$T/c" "$T/c2" && cp "$T/c" "$T/ck" && cp "$T/c" "$T/cbad"
seeded=$(q "$T/c" "SELECT COUNT(*) FROM packings WHERE gamma = 0")
expect_out 0 "68 packings ($seeded seeded, 0 from earlier walks, $((68 - seeded)) new and stored)" \
  walk "$T/c" --gamma 0 --threads 1
[ "$(q "$T/c" "SELECT COUNT(*) FROM walk_packings")" = $((68 - seeded)) ] || { echo "FAIL: walk_packings rows"; fail=1; }
[ "$(q "$T/c" "SELECT closed, packings FROM walks WHERE gamma = 0")" = "1|68" ] || { echo "FAIL: walks row"; fail=1; }
# no seeded key is stored again, and the hits are the seeds' only
[ "$(q "$T/c" "SELECT COUNT(*) FROM walk_packings w JOIN packings p ON p.network_key = w.network_key AND p.gamma = w.gamma")" = 0 ] \
  || { echo "FAIL: a seeded packing stored as a walk packing"; fail=1; }
[ "$(q "$T/c" "SELECT COUNT(*) FROM hits")" = 30 ] || { echo "FAIL: the walk added hits"; fail=1; }
# a rerun finds the same closure and stores nothing
expect_out 0 "68 packings ($seeded seeded, $((68 - seeded)) from earlier walks, 0 new" walk "$T/c" --gamma 0
# 2 threads: the same rows
"$J" walk "$T/c2" --gamma 0 --threads 2 -q || { echo "FAIL: walk on 2 threads"; fail=1; }
rows "$T/c" >"$T/r1" && rows "$T/c2" >"$T/r2"
cmp -s "$T/r1" "$T/r2" || { echo "FAIL: the walk stored other rows on 2 threads"; fail=1; }
# SIGKILL mid-walk: nothing stored, the rerun is the whole walk
"$J" walk "$T/ck" --gamma 0 --threads 1 -q & pid=$!
sleep 1; kill -9 $pid 2>/dev/null; wait $pid 2>/dev/null
n=$(q "$T/ck" "SELECT COUNT(*) FROM sqlite_master WHERE name = 'walk_packings'")
[ "$n" = 0 ] || [ "$(q "$T/ck" "SELECT COUNT(*) FROM walk_packings")" = 0 ] \
  || [ "$(q "$T/ck" "SELECT COUNT(*) FROM walk_packings")" = $((68 - seeded)) ] || { echo "FAIL: a killed walk stored part of its packings"; fail=1; }
"$J" walk "$T/ck" --gamma 0 -q || { echo "FAIL: walk after a kill"; fail=1; }
rows "$T/ck" >"$T/rk"
cmp -s "$T/r1" "$T/rk" || { echo "FAIL: the walk rerun after a kill stored other rows"; fail=1; }
# export sees them (origin: packing_id w<id>), and only them with --origin walk
expect_out 0 "68 packings as csv ($seeded seeded, $((68 - seeded)) found by the walk)" export "$T/c" --format csv --gamma 0 -o "$T/e.csv"
[ "$(grep -c ',w[0-9]*,' "$T/e.csv")" = $((68 - seeded)) ] || { echo "FAIL: export csv lacks the walk rows"; fail=1; }
expect_out 0 "$((68 - seeded)) packings as jsonl" export "$T/c" --origin walk -o "$T/w.jsonl"
grep -q '"protocol":"walk"' "$T/w.jsonl" || { echo "FAIL: a walk record does not say it is one"; fail=1; }
expect_out 0 "$seeded packings as jsonl" export "$T/c" --origin seeds -o "$T/s.jsonl"
# stats: the walk's closure beside the seeds' count (summary.json "walk"); the basin statistics
# are the seeds' (30 hits)
"$J" stats "$T/c" --out "$T/st" --no-plot 2>/dev/null || { echo "FAIL: stats"; fail=1; }
/usr/bin/python3 - "$T/st/summary.json" $((68 - seeded)) "$seeded" <<'PY' || { echo "FAIL: stats summary.json walk"; fail=1; }
import json, sys
s = json.load(open(sys.argv[1]))
w = s["walk"]
assert len(w) == 1 and w[0]["gamma"] == 0 and w[0]["closed"] and w[0]["packings"] == 68, w
assert w[0]["walk_only"] == int(sys.argv[2]) and w[0]["seeded_distinct"] == int(sys.argv[3]), w
assert s["per_gamma"][0]["seeds"] == 30, s["per_gamma"]
PY
# check re-derives every walk packing
expect_out 0 "$((68 - seeded))/$((68 - seeded)) re-derived walk packings certified" check "$T/c"
# a damaged walk record fails check
q "$T/c2" "UPDATE walk_packings SET phi = phi + 1e-6 WHERE walk_packing_id = 1"
expect_out 1 "walk packing 1" check "$T/c2"
# bad input: exit 2 naming the option; the catalogue untouched
cp "$T/cbad" "$T/cbad.copy"
expect_out 2 "--gamma" walk "$T/cbad"
expect_out 2 "one value" walk "$T/cbad" --gamma 0,0.1
expect_out 2 "--rule" walk "$T/cbad" --gamma 0 --rule bogus
expect_out 2 "--depth" walk "$T/cbad" --gamma 0 --depth 2
expect_out 2 "--max-packings" walk "$T/cbad" --gamma 0 --max-packings -1
expect_out 2 "--origin" export "$T/cbad" --origin bogus
expect_out 4 "does not exist" walk "$T/nothere" --gamma 0
same_bytes "a refused walk" "$T/cbad" "$T/cbad.copy"

[ $fail -eq 0 ] && echo "cli_walk: all cases passed"
exit $fail
