#!/usr/bin/env bash
# The paper's theory, reproduced (issue 5): protocol-1 and protocol-2 ensembles for
# N = 32, 64, 128, 256, 512 (>= 100 trajectories each), then the tables, figures and
# results/theory/README.md. Resumable: rerunning skips the seeds already written in
# results/theory/runs/. About 30 min on 2 cores (the N = 512 shear runs dominate).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
R=results/theory/runs
T="${THREADS:-$(nproc)}"
mkdir -p "$R"
: > results/theory/timing.txt
run() {  # name, then the ensemble arguments
  local name=$1; shift
  local t0=$SECONDS
  $J ensemble --threads "$T" --out "$R/$name" "$@"
  echo "$name $((SECONDS - t0)) s: jamfam ensemble $*" >> results/theory/timing.txt
}
run n32  --n 32  --seeds 0:500 --gamma 0:0.5:0.1 --phi 0.795:0.845:0.005,0.824,0.832 --gamma-max 1
run n64  --n 64  --seeds 0:400 --gamma 0 --phi 0.80:0.845:0.005 --gamma-max 1
run n128 --n 128 --seeds 0:200 --gamma 0 --phi 0.815:0.845:0.005 --gamma-max 0.5
run n256 --n 256 --seeds 0:200 --gamma 0
run n512 --n 512 --seeds 0:100 --gamma 0 --phi 0.825:0.845:0.005 --gamma-max 0.3
t0=$SECONDS
$J theory "$R/n32" "$R/n64" "$R/n128" "$R/n256" "$R/n512" --out results/theory
echo "theory $((SECONDS - t0)) s: jamfam theory" >> results/theory/timing.txt
/usr/bin/python3 scripts/write_theory_readme.py results/theory
