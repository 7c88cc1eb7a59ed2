#!/usr/bin/env bash
# The paper's theory, reproduced (issue 5): protocol-1 and protocol-2 ensembles for
# N = 32, 64, 128, 256, 512 (>= 100 trajectories each), protocol 3 for N = 32, 128, 512,
# then the tables, figures and results/theory/README.md. Resumable: rerunning skips the
# seeds already written in results/theory/runs/. 52 min on 2 cores, measured (the N = 512 shear
# runs dominate); results/theory/timing.txt has the last run's stages.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
R=results/theory/runs
T="${THREADS:-$(nproc)}"
mkdir -p "$R"
# timing.txt: one line per stage, "name seconds s: command"; a resumed stage adds its time to
# the line already there, so the file always holds what the whole computation cost.
timing() {  # name seconds command...
  local name=$1 secs=$2; shift 2
  local f=results/theory/timing.txt old=0
  touch "$f"
  old=$(awk -v n="$name" '$1 == n {print $2}' "$f")
  grep -v "^$name " "$f" > "$f.tmp" || true
  echo "$name $((secs + ${old:-0})) s: $*" >> "$f.tmp"
  mv "$f.tmp" "$f"
}
run() {  # name (its directory: the name up to a "-"), then the ensemble arguments
  local name=$1; shift
  local t0=$SECONDS
  $J ensemble --threads "$T" --out "$R/${name%%-*}" "$@"
  timing "$name" $((SECONDS - t0)) jamfam ensemble "$@"
}
run n32  --n 32  --seeds 0:500 --gamma 0:0.5:0.1 --phi 0.795:0.845:0.005,0.824,0.832 --gamma-max 1
run n64  --n 64  --seeds 0:400 --gamma 0 --phi 0.80:0.845:0.005 --gamma-max 1
run n128 --n 128 --seeds 0:200 --gamma 0 --phi 0.815:0.845:0.005 --gamma-max 0.5
run n256 --n 256 --seeds 0:200 --gamma 0
run n512 --n 512 --seeds 0:100 --gamma 0 --phi 0.825:0.845:0.005 --gamma-max 0.3
# Protocol 3 (pure shear, appendix C) into the same directories (p3.csv).
run n32-pure  --n 32  --seeds 0:200 --phi 0.81:0.84:0.01 --pure --gamma-max 5
run n128-pure --n 128 --seeds 0:100 --phi 0.82:0.84:0.01 --pure --gamma-max 1
run n512-pure --n 512 --seeds 0:50  --phi 0.835,0.84 --pure --gamma-max 0.3
t0=$SECONDS
$J theory "$R/n32" "$R/n64" "$R/n128" "$R/n256" "$R/n512" --out results/theory
grep -v "^theory " results/theory/timing.txt > results/theory/timing.tmp || true
echo "theory $((SECONDS - t0)) s: jamfam theory" >> results/theory/timing.tmp
mv results/theory/timing.tmp results/theory/timing.txt
/usr/bin/python3 scripts/write_theory_readme.py results/theory
