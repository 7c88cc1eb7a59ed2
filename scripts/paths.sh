#!/usr/bin/env bash
# Issue 16 item 5: shear paths across the plane for N = 16 and 32 (results/graph/paths/).
# For each N: protocol 1 at gamma = 0, 0.1, ..., 0.5 (PATH_SEEDS seeds each, default 2000: the seeds of scripts/density_study.sh) into
# results/catalogues/paths-n<N>.sqlite, then `jamfam paths` (a path from every seeded family, or
# PATH_MAX paths, default 0: all; span 1) writing results/graph/paths/n<N>/{paths.csv,summary.json},
# then scripts/paths.py for the statistics and the path maps. Resumable (enumerate and paths
# are); times in results/graph/paths/timing.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
OUT=results/graph/paths
mkdir -p results/catalogues "$OUT"
: > "$OUT/timing.txt.new"  # replaced at the end: a killed run keeps the last complete timing
for N in ${PATH_NS:-16 32}; do
  cat=results/catalogues/paths-n$N.sqlite
  t=$SECONDS
  $J enumerate --n "$N" --gamma 0:0.5:0.1 --seeds 0:"${PATH_SEEDS:-2000}" -c "$cat" -q
  echo "N = $N enumerate (6 gammas x ${PATH_SEEDS:-2000} seeds): $((SECONDS - t)) s" | tee -a "$OUT/timing.txt.new"
  t=$SECONDS
  mkdir -p "$OUT/n$N"
  $J paths "$cat" --span 1 --max-paths "${PATH_MAX:-0}" --out "$OUT/n$N" -q 2> "$OUT/n$N/paths.log" || {
    cat "$OUT/n$N/paths.log"; exit 1; }
  tail -n 1 "$OUT/n$N/paths.log"
  echo "N = $N paths (trace, paths, check): $((SECONDS - t)) s" | tee -a "$OUT/timing.txt.new"
done
t=$SECONDS
PATH_NS="${PATH_NS:-16 32}" /usr/bin/python3 scripts/paths.py > "$OUT/paths_py.log"
echo "scripts/paths.py: $((SECONDS - t)) s" | tee -a "$OUT/timing.txt.new"
mv "$OUT/timing.txt.new" "$OUT/timing.txt"
