#!/usr/bin/env bash
# `jamfam walk` on 1 and 2 threads at one gamma: from the same catalogue (30 protocol-1 seeds),
# alternating 1 and 2 threads, REPS times each; prints every wall time, the medians, their ratio,
# the vertices and edges, the cost per edge, and checks that both thread counts stored the same
# rows. Usage: bench/bench_walk.sh [build dir] [reps]; BENCH_NS="6 8", BENCH_GAMMA=0.
set -euo pipefail
B=${1:-build}
REPS=${2:-3}
G=${BENCH_GAMMA:-0}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
for N in ${BENCH_NS:-6}; do
  "$B/jamfam" enumerate --n "$N" --gamma "$G" --seeds 0:30 -c "$T/seed.sqlite" -q 2>/dev/null
  : > "$T/t1"; : > "$T/t2"
  for r in $(seq "$REPS"); do
    for th in 1 2; do
      rm -f "$T/c.sqlite"*
      cp "$T/seed.sqlite" "$T/c.sqlite"
      s=$(date +%s.%N)
      "$B/jamfam" walk "$T/c.sqlite" --gamma "$G" --threads $th -q
      e=$(date +%s.%N)
      awk -v a="$s" -v b="$e" 'BEGIN {printf "%.2f\n", b - a}' >> "$T/t$th"
      sqlite3 "$T/c.sqlite" "SELECT network_key, phi FROM walk_packings ORDER BY walk_packing_id" | md5sum | cut -c1-12 > "$T/h$th"
    done
    cmp -s "$T/h1" "$T/h2" || { echo "N = $N: 1 and 2 threads stored different walk packings"; exit 1; }
  done
  read -r packings vertices edges < <(sqlite3 -separator ' ' "$T/c.sqlite" "SELECT packings, vertices, edges FROM walks")
  m1=$(median < "$T/t1") m2=$(median < "$T/t2")
  echo "N = $N, gamma = $G: walk 1 thread $(tr '\n' ' ' < "$T/t1")s, 2 threads $(tr '\n' ' ' < "$T/t2")s;" \
    "medians $m1 s / $m2 s = $(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')x;" \
    "$packings packings, $vertices vertices, $edges edges, $(awk -v a="$m1" -v e="$edges" 'BEGIN {printf "%.0f", 1e6 * a / e}') us per edge on 1 thread;" \
    "rows identical ($(cat "$T/h1"))"
  rm -f "$T/seed.sqlite"*
done
