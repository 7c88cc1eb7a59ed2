#!/usr/bin/env bash
# The paper's appendix A (issue 7, first step): N = 64 bidisperse spheres, protocol 1 (P1) and
# protocol 2 (strain to jam), then P1 against its prediction from protocol 2 and the exponent
# beta, into results/theory-3d/. Resumable like scripts/theory.sh. About 10 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
R=results/theory-3d/runs
mkdir -p "$R"
t0=$SECONDS
$J ensemble --dim 3 --n 64 --seeds 0:300 --gamma 0 --phi 0.595:0.645:0.005 --gamma-max 1 --threads "${THREADS:-$(nproc)}" --out "$R/n64"
echo "n64 $((SECONDS - t0)) s: jamfam ensemble --dim 3 --n 64 --seeds 0:300 --gamma 0 --phi 0.595:0.645:0.005 --gamma-max 1" > results/theory-3d/timing.txt
$J theory "$R/n64" --out results/theory-3d
/usr/bin/python3 scripts/write_theory_readme.py results/theory-3d --dim 3
