#!/usr/bin/env bash
# The paper's appendix A (issue 7): N = 64 bidisperse spheres, protocol 1 (P1) and protocol 2
# (strain to jam), then P1 against its prediction from protocol 2 and the exponent beta, into
# results/theory-3d/; N = 32 as well, for a second beta, and with THEORY3D_N128=1 also N = 128.
# Resumable like scripts/theory.sh.
# About 15 min on 2 cores (measured 14 min 45 s: N = 64 705 s, N = 32 177 s).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
R=results/theory-3d/runs
mkdir -p "$R"
# Timings go to a scratch file and replace timing.txt only when every stage has run, so an
# interrupted run leaves the last complete timings in place. (A resumed run times only the
# part it did.)
tt=$(mktemp)
stage() {  # stage NAME ARGS...: one ensemble run, timed
  local name=$1 t0=$SECONDS
  shift
  $J ensemble "$@" --threads "${THREADS:-$(nproc)}" --out "$R/$name"
  echo "$name: $((SECONDS - t0)) s, jamfam ensemble $*" >> "$tt"
}
stage n64 --dim 3 --n 64 --seeds 0:300 --gamma 0 --phi 0.595:0.645:0.005 --gamma-max 1
stage n32 --dim 3 --n 32 --seeds 0:300 --gamma 0 --phi 0.595:0.645:0.005 --gamma-max 1
dirs=("$R/n32" "$R/n64")
# A third N for beta, beyond the appendix (~20 min more on 2 cores): THEORY3D_N128=1.
if [ "${THEORY3D_N128:-0}" = 1 ]; then
  stage n128 --dim 3 --n 128 --seeds 0:150 --gamma 0 --phi 0.615:0.645:0.005 --gamma-max 1
  dirs+=("$R/n128")
fi
mv "$tt" results/theory-3d/timing.txt
$J theory "${dirs[@]}" --out results/theory-3d
/usr/bin/python3 scripts/write_theory_readme.py results/theory-3d --dim 3
