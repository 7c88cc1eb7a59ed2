#!/usr/bin/env bash
# Every methods benchmark of issue 6 in one session, then the charts into results/methods/
# (docs/methods.md discusses them). About 10 min on 2 cores; run it on an otherwise idle
# machine (timings). LAMMPS parts are skipped, with a message, if lmp is not installed.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh -DJAMFAM_BUILD_BENCH=ON
mkdir -p results/methods results/bench
B=build/bench
$B/bench_methods results/methods/methods.csv 10 6 16 32 128
$B/bench_tracer results/methods/tracer.csv 12 6 16
$B/bench_linalg results/methods/linalg.csv 21 > /dev/null
$B/bench_threshold results/methods/threshold.csv 20 16 32
$B/bench_pairs results/bench/pairs.csv
if command -v lmp > /dev/null; then
  bench/bench_lammps.sh build 512 0.86 5000 5
  rm -f results/bench/protocol1_lammps.csv  # this session's runs only
  bench/bench_lammps_protocol1.sh build 32 10
else
  echo "methods.sh: LAMMPS (lmp) not installed (apt-get install lammps): no outside reference this run" >&2
fi
L=results/bench/protocol1_lammps.csv
/usr/bin/python3 scripts/plot_methods.py results/methods/methods.csv results/methods results/methods/tracer.csv \
  "$([ -f $L ] && echo $L || echo -)"
