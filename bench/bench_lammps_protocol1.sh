#!/usr/bin/env bash
# The paper's protocol 1 driven through LAMMPS' FIRE (box compression, bisection into the
# 1e-16 window, bench_fire protocol1 writes the input) against jamfam's default onset finder
# (FIRE + early Newton, certified exact onset), from the same random starts, one core each,
# in one run. Prints per seed: CPU seconds of each, phi_J of each, and the median ratio;
# appends to results/bench/protocol1_lammps.csv.
# usage: bench/bench_lammps_protocol1.sh [BUILD_DIR] [N] [SEEDS]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; N=${2:-32}; S=${3:-10}
command -v lmp >/dev/null || { echo "bench_lammps_protocol1: LAMMPS (lmp) not installed: apt-get install lammps" >&2; exit 4; }
W=$(mktemp -d)
mkdir -p results/bench
CSV=results/bench/protocol1_lammps.csv
[ -f "$CSV" ] || echo "date,N,seed,lammps_cpu_s,jamfam_cpu_s,phi_lammps,phi_jamfam" > "$CSV"
ratios=()
for ((s = 0; s < S; s++)); do
  "$B/bench/bench_fire" protocol1 "$N" "$s" "$W/$s"
  lt=$( { /usr/bin/time -f "%U %S" bash -c "cd '$W/$s' && OMP_NUM_THREADS=1 lmp -in in.lmp -log log.lammps -screen none" || true; } 2>&1 | tail -1 | awk '{print $1 + $2}')
  lphi=$(grep '^PROTOCOL1' "$W/$s/log.lammps" | awk '{print $3}' || true)
  # LAMMPS aborts when a random start has two disks closer than the table start (0.05 sigma).
  lphi=${lphi:-aborted}
  # jam exits 3 when the seed does not certify (hyperstatic): recorded as phi_J = failed.
  jt=$( { /usr/bin/time -f "%U %S" "$B/jamfam" jam --n "$N" --gamma 0 --seed "$s" --threads 1 -q -o "$W/j$s.jsonl" || true; } 2>&1 | tail -1 | awk '{print $1 + $2}')
  jphi=$(grep -o '"phi":[0-9.e-]*' "$W/j$s.jsonl" 2>/dev/null | head -1 | cut -d: -f2)
  jphi=${jphi:-failed}
  echo "seed $s: LAMMPS $lt s phi_J $lphi | jamfam $jt s phi_J $jphi"
  echo "$(date -u +%F),$N,$s,$lt,$jt,$lphi,$jphi" >> "$CSV"
  [ "$lphi" = aborted ] || [ "$jphi" = failed ] || ratios+=("$(awk -v a="$lt" -v b="$jt" 'BEGIN {print (b > 0 ? a / b : 0)}')")
done
printf '%s\n' "${ratios[@]}" | sort -g | awk '{a[NR]=$1} END {print "median CPU ratio LAMMPS / jamfam:", a[int((NR+1)/2)]}'
rm -rf "$W"
