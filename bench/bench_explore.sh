#!/usr/bin/env bash
# `jamfam explore` on 1 and 2 threads: the N = 10 and N = 12 graphs seeded at gamma = 0 and
# 0.25 (2000 seeds each), from the same traced catalogue, alternating 1 and 2 threads, REPS
# times each; prints every wall time, the medians and their ratio, and checks that both
# thread counts stored the same families. Usage: bench/bench_explore.sh [build dir] [reps]
set -euo pipefail
B=${1:-build}
REPS=${2:-3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
for N in ${BENCH_NS:-10 12}; do  # BENCH_NS="10" for one N
  "$B/jamfam" enumerate --n $N --gamma 0,0.25 --seeds 0:2000 -c "$T/seed.sqlite" -q 2>/dev/null
  "$B/jamfam" trace "$T/seed.sqlite" -q 2>/dev/null
  : > "$T/t1" ; : > "$T/t2"
  for r in $(seq "$REPS"); do
    for th in 1 2; do
      rm -f "$T/c.sqlite"*
      cp "$T/seed.sqlite" "$T/c.sqlite"
      s=$(date +%s.%N)
      "$B/jamfam" explore "$T/c.sqlite" --threads $th -q 2>/dev/null
      e=$(date +%s.%N)
      awk -v a="$s" -v b="$e" 'BEGIN {printf "%.2f\n", b - a}' >> "$T/t$th"
      sqlite3 "$T/c.sqlite" "SELECT family_id, network_key, gamma_min, gamma_max, origin_family_id FROM families ORDER BY 1" | md5sum | cut -c1-12 > "$T/h$th"
    done
    cmp -s "$T/h1" "$T/h2" || { echo "N = $N: 1 and 2 threads stored different families"; exit 1; }
  done
  m1=$(median < "$T/t1") m2=$(median < "$T/t2")
  echo "N = $N: explore 1 thread $(tr '\n' ' ' < "$T/t1")s, 2 threads $(tr '\n' ' ' < "$T/t2")s; medians $m1 s / $m2 s = $(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')x; families identical ($(cat "$T/h1"))"
  rm -f "$T/seed.sqlite"*
done
