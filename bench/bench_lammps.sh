#!/usr/bin/env bash
# FIRE per iteration: jamfam against LAMMPS' min_style fire on the same N = 512 configuration
# and harmonic potential (pair_style table), same time step and neighbour skin, one core each,
# measured in one run. Needs Debian's lammps (apt-get install lammps); prints the medians and
# their ratio and appends them to results/bench/fire_lammps.csv.
# usage: bench/bench_lammps.sh [BUILD_DIR] [N] [PHI] [ITERATIONS] [REPEATS]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; N=${2:-512}; PHI=${3:-0.86}; IT=${4:-5000}; REP=${5:-5}
command -v lmp >/dev/null || { echo "bench_lammps: LAMMPS (lmp) not installed: apt-get install lammps" >&2; exit 4; }
[ -x "$B/bench/bench_fire" ] || { echo "bench_lammps: build with -DJAMFAM_BUILD_BENCH=ON first" >&2; exit 4; }
W=$(mktemp -d)
J=$("$B/bench/bench_fire" "$N" "$PHI" "$IT" "$REP" "$W")
echo "$J"
(cd "$W" && OMP_NUM_THREADS=1 lmp -in in.lmp -log log.lammps -screen none)
L=$(awk -v it="$IT" '/^Loop time of/ {print 1e6 * $4 / it}' "$W/log.lammps" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
E=$(grep -A1 "Energy initial" "$W/log.lammps" | tail -1 | awk '{print $3}')
JU=$(echo "$J" | awk '/jamfam_fire_us_per_iteration/ {print $2}')
R=$(awk -v a="$L" -v b="$JU" 'BEGIN {printf "%.2f", a / b}')
echo "lammps_fire_us_per_iteration $L"
echo "lammps_final_v_per_n $E"
echo "ratio_lammps_over_jamfam $R"
mkdir -p results/bench
[ -f results/bench/fire_lammps.csv ] || echo "date,N,phi,iterations,repeats,jamfam_us,lammps_us,ratio" > results/bench/fire_lammps.csv
echo "$(date -u +%F),$N,$PHI,$IT,$REP,$JU,$L,$R" >> results/bench/fire_lammps.csv
rm -rf "$W"
