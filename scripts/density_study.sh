#!/usr/bin/env bash
# Is the density of jammed packings independent of gamma (the paper's assumption, Fig. 2c)?
# Enumerates N = 16 and N = 32 at gamma = 0, 0.1, ..., 0.5 (2000 seeds each) and writes the
# statistics and figures to results/enumerate/n16 and results/enumerate/n32 (the chi-square
# and KS tests are in gamma_independence.csv); then traces their families and writes the
# family tables (coverage.csv: how much of the gamma range families cover at each phi) to
# results/families/n16 and n32. About 8 minutes on 2 cores after the build.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
SEEDS=${JAMFAM_DENSITY_SEEDS:-2000}
for N in 16 32; do
  mkdir -p results/catalogues results/enumerate/n$N
  ./build/jamfam enumerate --n $N --gamma 0:0.5:0.1 --seeds 0:"$SEEDS" -c results/catalogues/n$N.sqlite -q
  ./build/jamfam stats results/catalogues/n$N.sqlite --out results/enumerate/n$N 2> results/enumerate/n$N/stats.log
  cat results/enumerate/n$N/stats.log
  mkdir -p results/families/n$N
  ./build/jamfam trace results/catalogues/n$N.sqlite -q
  ./build/jamfam families results/catalogues/n$N.sqlite --out results/families/n$N 2> results/families/n$N/families.log
  cat results/families/n$N/families.log
done
