#!/usr/bin/env bash
# The README's main job (for now): certified jammed packings by protocol 1 for N = 6 and
# N = 32 at gamma = 0.1, written to results/core/ and re-certified by `jamfam check`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
mkdir -p results/core
for N in 6 32; do
  out=results/core/n${N}_gamma0.1.jsonl
  ./build/jamfam jam --n "$N" --gamma 0.1 --seed 0 --count 20 -o "$out" 2> results/core/n${N}_gamma0.1.log
  tail -n 1 results/core/n${N}_gamma0.1.log
  ./build/jamfam check "$out" | tail -n 1
done
