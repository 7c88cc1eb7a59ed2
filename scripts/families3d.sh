#!/usr/bin/env bash
# Issue 7's first look at geometrical families in 3D: N = 8, 12, 16 bidisperse spheres
# enumerated by protocol 1 at gamma = 0, 0.05, ..., 0.95 (the mirror partners 1 - gamma
# included), every catalogued packing's family traced by continuation, then the enumeration
# statistics (results/families-3d/n<N>/stats/) and the family tables and figures
# (results/families-3d/n<N>/) and results/families-3d/README.md. Catalogues go to
# results/catalogues/3d-n<N>.sqlite (not committed); everything is resumable. ~5 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
mkdir -p results/catalogues results/families-3d
tt=$(mktemp)  # timings replace timing.txt only when every stage has run from scratch
fresh=1
for spec in 8:2000 12:500 16:300; do
  N=${spec%%:*} S=${spec##*:}
  cat=results/catalogues/3d-n$N.sqlite out=results/families-3d/n$N
  mkdir -p "$out/stats"
  t0=$SECONDS
  $J enumerate --dim 3 --n "$N" --gamma 0:0.95:0.05 --seeds 0:"$S" -c "$cat" -q
  t1=$SECONDS
  [ $((t1 - t0)) -ge 2 ] || fresh=0  # the catalogue was already complete: nothing was timed
  $J trace "$cat" --dim 3 -q
  t2=$SECONDS
  $J stats "$cat" --dim 3 --out "$out/stats" 2> "$out/stats/stats.log"
  $J families "$cat" --dim 3 --out "$out" 2> "$out/families.log"
  tail -n 3 "$out/families.log"
  echo "n$N: enumerate $((t1 - t0)) s (20 gamma x $S seeds), trace $((t2 - t1)) s" >> "$tt"
done
if [ $fresh -eq 1 ]; then mv "$tt" results/families-3d/timing.txt; else rm -f "$tt"; echo "timing.txt kept (a resumed run)"; fi
/usr/bin/python3 scripts/write_families3d_readme.py
