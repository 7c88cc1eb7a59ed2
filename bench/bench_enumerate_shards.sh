#!/usr/bin/env bash
# `jamfam enumerate` at N = 32 (gamma 0 and 0.1 x seeds 0:1000 = 2000 seeds): 1 and 2 threads,
# then as K = 1, 2, 4 shards (`--shard k/K`, one thread each, two at a time on the 2 cores)
# merged by `jamfam merge`: each shard's wall time, the merge's, and the merged export against
# the one-run export (byte for byte; exit 1 if they differ).
# Usage: bench/bench_enumerate_shards.sh [build dir]   (BENCH_N=32, BENCH_SEEDS=0:1000 to change)
set -euo pipefail
B=$(cd "${1:-build}" && pwd)
N=${BENCH_N:-32}
SEEDS=${BENCH_SEEDS:-0:1000}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
now() { date +%s.%N; }
dt() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", b - a}'; }
for th in 1 2; do
  s=$(now); "$B/jamfam" enumerate --n "$N" --gamma 0,0.1 --seeds "$SEEDS" --threads $th -c "$T/one$th.sqlite" -q 2>/dev/null; e=$(now)
  echo "threads $th: $(dt "$s" "$e") s"
done
"$B/jamfam" export "$T/one1.sqlite" -o "$T/one.jsonl" 2>/dev/null
for K in 1 2 4; do
  rm -rf "$T/sh"; mkdir "$T/sh"
  s=$(now)
  seq 1 "$K" | xargs -P 2 -I{} bash -c '
    s=$(date +%s.%N)
    "$0/jamfam" enumerate --n '"$N"' --gamma 0,0.1 --seeds '"$SEEDS"' --shard {}/'"$K"' --threads 1 -c "$1/sh/s{}.sqlite" -q 2>/dev/null
    e=$(date +%s.%N)
    awk -v a="$s" -v b="$e" "BEGIN {printf \"%.2f\n\", b - a}" > "$1/sh/time{}"' "$B" "$T"
  e=$(now)
  all=$(dt "$s" "$e")
  s=$(now); "$B/jamfam" merge "$T"/sh/s*.sqlite -o "$T/sh/m.sqlite" 2>/dev/null; e=$(now)
  "$B/jamfam" export "$T/sh/m.sqlite" -o "$T/sh/m.jsonl" 2>/dev/null
  cmp -s "$T/one.jsonl" "$T/sh/m.jsonl" || { echo "K = $K: the merged shards' export differs from one run's"; exit 1; }
  echo "shards K = $K: shard wall times $(cat "$T"/sh/time* | tr '\n' ' ')s (all $K, two at a time: $all s); merge $(dt "$s" "$e") s; export identical to one run's"
done
