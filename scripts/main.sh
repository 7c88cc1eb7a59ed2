#!/usr/bin/env bash
# The README's main job. Builds jamfam, then
#  1. enumerates every isostatic N = 6 packing at the 50 values gamma = 0, 0.02, ..., 0.98
#     (26 of them in [0, 0.5]; the rest are their mirror partners 1 - gamma) from 6000 seeds
#     each into results/catalogues/n6.sqlite (resumable: re-running continues where it stopped);
#  2. writes the enumeration statistics (CSV) and figures (PNG, SVG) to results/enumerate/n6/;
#  3. traces every geometrical family through the catalogued packings by continuation, closes
#     the family graph (`jamfam explore`: every family that continues from a new-contact end),
#     and writes the family map, the graph map and tables (vertices, edges, components), tau/P,
#     the protocol-2 panel, the parabola fits and pictures to results/families/n6/;
#  4. writes 20 certified packings by protocol 1 for N = 6 and N = 32 at gamma = 0.1 to
#     results/core/ and re-certifies them with `jamfam check`.
# About 10 minutes on 2 cores from a fresh clone (the build ~5 of them), 4.7 once built.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
mkdir -p results/catalogues results/enumerate/n6 results/families/n6 results/core
SEEDS=${JAMFAM_N6_SEEDS:-6000}
./build/jamfam enumerate --n 6 --gamma 0:0.98:0.02 --seeds 0:"$SEEDS" -c results/catalogues/n6.sqlite -q
./build/jamfam stats results/catalogues/n6.sqlite --out results/enumerate/n6 2> results/enumerate/n6/stats.log
cat results/enumerate/n6/stats.log
./build/jamfam trace results/catalogues/n6.sqlite -q
./build/jamfam explore results/catalogues/n6.sqlite -q
./build/jamfam families results/catalogues/n6.sqlite --out results/families/n6 2> results/families/n6/families.log
cat results/families/n6/families.log
for N in 6 32; do
  out=results/core/n${N}_gamma0.1.jsonl
  ./build/jamfam jam --n "$N" --gamma 0.1 --seed 0 --count 20 -o "$out" 2> results/core/n${N}_gamma0.1.log
  tail -n 1 results/core/n${N}_gamma0.1.log
  ./build/jamfam check "$out" | tail -n 1
done
