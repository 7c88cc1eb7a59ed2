#!/usr/bin/env bash
# Wall time of `jamfam enumerate` for 10000 seeds at one gamma (N = 6 and N = 32), on all
# cores, and the share of it spent in catalogue inserts. Usage: bench/bench_enumerate.sh [build dir]
set -euo pipefail
B=${1:-build}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for N in 6 32; do
  /usr/bin/time -f "N = $N: %e s wall, %U s user, %M kB max RSS" \
    "$B/jamfam" enumerate --n $N --gamma 0.1 --seeds 0:10000 -c "$T/n$N.sqlite" -q 2>&1 | grep -E "enumerate:|wall"
done
