#!/usr/bin/env bash
# Issue 16 groundwork: is a closed family graph complete? For each N (GRAPH_NS, default "6 8"),
# two closures seeded on offset gamma grids, A = 0, 0.02, ..., 0.98 and B = 0.01, 0.03, ..., 0.99
# (GRAPH_SEEDS seeds at each, default 2000, as scripts/graph.sh), each `jamfam explore`d until closed, are compared family by
# family (canonical network key and gamma_min modulo 1, to 1e-8). A family in one closure only
# lies on a chain of families that no gamma of the other grid crosses: what a closure misses
# whatever its seeds. Writes results/graph/completeness.md (scripts/write_completeness.py).
# Catalogues in results/catalogues/complete-n<N>-{a,b}.sqlite; resumable (enumerate and explore).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
SEEDS=${GRAPH_SEEDS:-2000}
mkdir -p results/catalogues results/graph
for N in ${GRAPH_NS:-6 8}; do
  for g in a b; do
    cat=results/catalogues/complete-n$N-$g.sqlite
    grid=$([ $g = a ] && echo 0:0.98:0.02 || echo 0.01:0.99:0.02)
    t0=$SECONDS
    $J enumerate --n "$N" --gamma "$grid" --seeds 0:"$SEEDS" -c "$cat" -q
    $J explore "$cat" -q 2> "results/graph/completeness-n$N-$g.log"  # a failure stops the script
    grep "^explore: trace pass" "results/graph/completeness-n$N-$g.log"
    echo "n$N-$g: grid $grid, $SEEDS seeds, enumerate + explore $((SECONDS - t0)) s"
  done
done | tee results/graph/completeness.log
/usr/bin/python3 scripts/write_completeness.py ${GRAPH_NS:-6 8}
