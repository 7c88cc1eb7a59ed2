#!/usr/bin/env bash
# `jamfam trace` on the N = 16 density-study seeds (2000 x gamma 0, 0.1, ..., 0.5): (1) 1 and 2
# threads, alternating, REPS times each: every wall time, the medians and their ratio (the
# target: >= 1.7x with 2 threads, issue 18; exit 1 below it); (2) as K = 1, 2, 4 shards
# (`trace --shard k/K`, one thread each, two at a time on the 2 cores), then `trace --merge`
# (2 threads): traces made (against the one pass's families), each shard's wall time, the
# merge's. Every run must store the one pass's families (ids, starts, ends, members: a hash;
# it differs between runs of the script, as packing ids follow enumerate's insertion order).
# Usage: bench/bench_trace.sh [build dir] [reps]    (BENCH_N=16, BENCH_SEEDS=0:2000 to change)
set -euo pipefail
B=$(cd "${1:-build}" && pwd)
REPS=${2:-2}
N=${BENCH_N:-16}
SEEDS=${BENCH_SEEDS:-0:2000}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
now() { date +%s.%N; }
dt() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", b - a}'; }
families_hash() {
  sqlite3 "$1" "SELECT family_id, network_key, start_packing_id, printf('%.17g', gamma_min),
                printf('%.17g', gamma_max), end_low, end_high, mirror_family_id FROM families ORDER BY 1;
                SELECT packing_id, family_id FROM family_members ORDER BY 1;
                SELECT COUNT(*) FROM family_points;" | md5sum | cut -c1-12
}
"$B/jamfam" enumerate --n "$N" --gamma 0:0.5:0.1 --seeds "$SEEDS" -c "$T/seed.sqlite" -q 2>/dev/null
packings=$(sqlite3 "$T/seed.sqlite" 'SELECT COUNT(*) FROM packings WHERE hyperstatic = 0')
echo "N = $N, seeds $SEEDS x gamma 0:0.5:0.1: $packings isostatic packings to trace"

# (1) threads
: > "$T/t1"; : > "$T/t2"
for r in $(seq "$REPS"); do
  for th in 1 2; do
    rm -f "$T/c.sqlite"*; cp "$T/seed.sqlite" "$T/c.sqlite"
    s=$(now); "$B/jamfam" trace "$T/c.sqlite" --threads $th -q 2>/dev/null; e=$(now)
    dt "$s" "$e" >> "$T/t$th"; echo >> "$T/t$th"
    families_hash "$T/c.sqlite" > "$T/h$th"
  done
  cmp -s "$T/h1" "$T/h2" || { echo "1 and 2 threads stored different families"; exit 1; }
done
want=$(cat "$T/h1")
fams=$(sqlite3 "$T/c.sqlite" 'SELECT COUNT(*) FROM families')
m1=$(median < "$T/t1") m2=$(median < "$T/t2")
ratio=$(awk -v a="$m1" -v b="$m2" 'BEGIN {printf "%.2f", a / b}')
echo "threads: 1 thread $(tr '\n' ' ' < "$T/t1")s, 2 threads $(tr '\n' ' ' < "$T/t2")s; medians $m1 s / $m2 s = ${ratio}x; $fams families, identical ($want)"

# (2) shards: each shard on one thread, two at a time; then the merge on two threads.
for K in 1 2 4; do
  rm -rf "$T/sh"; mkdir "$T/sh"
  rm -f "$T/c.sqlite"*; cp "$T/seed.sqlite" "$T/c.sqlite"
  s=$(now)
  seq 1 "$K" | xargs -P 2 -I{} bash -c '
    s=$(date +%s.%N)
    "$0/jamfam" trace "$1/c.sqlite" --shard {}/'"$K"' --out "$1/sh/t{}.sqlite" --threads 1 -q 2>/dev/null
    e=$(date +%s.%N)
    awk -v a="$s" -v b="$e" "BEGIN {printf \"%.2f\n\", b - a}" > "$1/sh/time{}"' "$B" "$T"
  e=$(now)
  shards_wall=$(dt "$s" "$e")
  traces=0
  for k in $(seq 1 "$K"); do traces=$((traces + $(sqlite3 "$T/sh/t$k.sqlite" 'SELECT COUNT(*) FROM families'))); done
  times=$(cat "$T"/sh/time* | tr '\n' ' ')
  sum=$(cat "$T"/sh/time* | awk '{s += $1} END {printf "%.2f", s}')
  max=$(cat "$T"/sh/time* | sort -g | tail -1)
  s=$(now)
  "$B/jamfam" trace "$T/c.sqlite" --merge "$T"/sh/t*.sqlite --threads 2 -q 2> "$T/merge.log"
  e=$(now)
  [ "$(families_hash "$T/c.sqlite")" = "$want" ] || { echo "K = $K: the merged shards differ from one pass"; exit 1; }
  echo "shards K = $K: $traces traces for $fams families (+$(awk -v a="$traces" -v b="$fams" 'BEGIN {printf "%.1f", 100 * (a - b) / b}')%); shard wall times ${times}s (sum $sum s, longest $max s; all $K, two at a time: $shards_wall s); merge $(dt "$s" "$e") s ($(grep -o '[0-9]* traced here' "$T/merge.log")); identical to one pass"
done
awk -v r="$ratio" 'BEGIN {exit !(r >= 1.7)}' || { echo "FAIL: 2 threads ${ratio}x < 1.7x"; exit 1; }
