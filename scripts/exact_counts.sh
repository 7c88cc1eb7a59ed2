#!/usr/bin/env bash
# Issue 16: what the closed family graphs say (results/graph/exact/, summarised in
# results/graph/README.md). Stages, each resumable (enumerate and explore are), times in
# results/graph/exact/timing.txt:
#  1. the exact sets of N = 6 and 8: protocol 1 on the fine grid gamma = 0, 0.005, ..., 0.995
#     (EXACT_SEEDS seeds at each, default 2000) into results/catalogues/truth-n<N>.sqlite, then
#     `jamfam explore` (closed under the vertices and the mirror);
#     N = 8 also DEEP_SEEDS more seeds (default 10000: seeds 2000 ...) on 0, 0.02, ..., 0.98 into
#     results/catalogues/deep-n8.sqlite (its basins are small: 2000 seeds hit ~60% at a gamma);
#  2. the offset-grid closures of scripts/graph_completeness.sh (0.02 grids, 2000 seeds), which
#     the exact set is the union with, and which measure what one closure misses;
#  3. counts against N: protocol 1 at gamma = 0 and 0.123 for N = 6, 8, 10, 12, 14 (COUNT_SEEDS
#     seeds, default 20000) into results/catalogues/counts-n<N>.sqlite;
#  4. the N = 6 seeding check: gamma = 0 and 0.1 with SAT_SEEDS seeds (default 100000) into
#     results/catalogues/sat-n6.sqlite: how many seeds it takes to find the exact count (then
#     explored: what it finds beyond joins the N = 6 set);
#  5. scripts/exact_density.py: the tables, figures and summary.json of results/graph/exact/;
#  6. the parabola on every family of N = 6-14 (scripts/parabola.py, results/graph/parabola/),
#     on the closed graphs of scripts/graph.sh (N = 8-14, run here) and the main job (N = 6);
#  7. shear paths across the plane for N = 16 and 32 (scripts/paths.sh, results/graph/paths/).
# The main job's catalogue (results/catalogues/n6.sqlite, scripts/main.sh) joins the N = 6 union
# when present.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
OUT=results/graph/exact
mkdir -p results/catalogues "$OUT"
: > "$OUT/timing.txt.new"  # replaced at the end: a killed run keeps the last complete timing
stage() { echo "$1: $2 s" | tee -a "$OUT/timing.txt.new"; }
t=$SECONDS
for N in 6 8; do
  cat=results/catalogues/truth-n$N.sqlite
  $J enumerate --n "$N" --gamma 0:0.995:0.005 --seeds 0:"${EXACT_SEEDS:-2000}" -c "$cat" -q
  $J explore "$cat" -q 2> "$OUT/explore-n$N.log"
  tail -n 1 "$OUT/explore-n$N.log"
done
DEEP=$((2000 + ${DEEP_SEEDS:-10000}))
$J enumerate --n 8 --gamma 0:0.98:0.02 --seeds 2000:"$DEEP" -c results/catalogues/deep-n8.sqlite -q
$J explore results/catalogues/deep-n8.sqlite -q 2> "$OUT/explore-deep-n8.log"
tail -n 1 "$OUT/explore-deep-n8.log"
stage "1. exact sets N = 6, 8 (200 gammas x ${EXACT_SEEDS:-2000} seeds; N = 8 also 50 x ${DEEP_SEEDS:-10000}; explore)" $((SECONDS - t))
t=$SECONDS
GRAPH_NS="6 8" scripts/graph_completeness.sh > /dev/null
stage "2. offset 0.02-grid closures N = 6, 8 (scripts/graph_completeness.sh)" $((SECONDS - t))
t=$SECONDS
for N in 6 8 10 12 14; do
  $J enumerate --n "$N" --gamma 0,0.123 --seeds 0:"${COUNT_SEEDS:-20000}" -c results/catalogues/counts-n$N.sqlite -q
done
stage "3. counts at gamma 0, 0.123, N = 6-14 (${COUNT_SEEDS:-20000} seeds)" $((SECONDS - t))
t=$SECONDS
$J enumerate --n 6 --gamma 0,0.1 --seeds 0:"${SAT_SEEDS:-100000}" -c results/catalogues/sat-n6.sqlite -q
$J explore results/catalogues/sat-n6.sqlite -q 2> "$OUT/explore-sat-n6.log"  # joins the N = 6 set
stage "4. N = 6 seeding check at gamma 0, 0.1 (${SAT_SEEDS:-100000} seeds)" $((SECONDS - t))
t=$SECONDS
/usr/bin/python3 scripts/exact_density.py > "$OUT/exact_density.log"
stage "5. tables and figures (scripts/exact_density.py)" $((SECONDS - t))
t=$SECONDS
GRAPH_NS="8 10 12 14" scripts/graph.sh > /dev/null
/usr/bin/python3 scripts/parabola.py > /dev/null
stage "6. closed graphs N = 8-14 (scripts/graph.sh) and the parabola on every family (scripts/parabola.py)" $((SECONDS - t))
t=$SECONDS
scripts/paths.sh > /dev/null
stage "7. shear paths N = 16, 32 (scripts/paths.sh)" $((SECONDS - t))
mv "$OUT/timing.txt.new" "$OUT/timing.txt"
