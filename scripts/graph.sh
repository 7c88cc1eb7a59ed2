#!/usr/bin/env bash
# Issue 15: the family graph for N = 8, 10, 12 (set GRAPH_NS to change, e.g. "8 10 12 14").
# For each N: protocol 1 at gamma = 0 and 0.25 (GRAPH_SEEDS seeds each, default 2000) into
# results/catalogues/graph-n<N>.sqlite, `jamfam explore` (a trace pass, then every edge of the
# family graph traced from its vertex until none is left), and the family and graph tables and
# figures in results/graph/n<N>/ (families.csv with each family's origin, vertices.csv,
# edges.csv, components.csv, graph_map.png). Stage times go to results/graph/n<N>/timing.txt
# when both stages ran from scratch. N = 6 is the main job's (results/families/n6/).
# Then results/graph/README.md. Resumable (enumerate and explore both are).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
SEEDS=${GRAPH_SEEDS:-2000}
mkdir -p results/catalogues results/graph
for N in ${GRAPH_NS:-8 10 12}; do
  cat=results/catalogues/graph-n$N.sqlite out=results/graph/n$N
  mkdir -p "$out"
  t0=$SECONDS fresh=1
  [ -e "$cat" ] && fresh=0
  $J enumerate --n "$N" --gamma 0,0.25 --seeds 0:"$SEEDS" -c "$cat" -q
  t1=$SECONDS
  [ $fresh -eq 1 ] && : > "$out/explore.log"
  $J explore "$cat" -q 2>> "$out/explore.log"  # appended: a resumed run's counts add up
  t2=$SECONDS
  grep "^explore: trace pass" "$out/explore.log" | tail -n 1
  $J families "$cat" --out "$out" 2> "$out/families.log"
  if [ $fresh -eq 1 ]; then
    echo "n$N: enumerate $((t1 - t0)) s (2 gamma x $SEEDS seeds), explore $((t2 - t1)) s" > "$out/timing.txt"
  else
    echo "n$N: $out/timing.txt kept (a resumed run)"
  fi
done
/usr/bin/python3 scripts/write_graph_readme.py
