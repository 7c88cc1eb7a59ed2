#!/usr/bin/env bash
# Explore across nodes against one explore, on this machine: the N graph seeded at gamma = 0 and
# 0.25 (SEEDS seeds each), traced; then, alternating, REPS times each:
#   one:  jamfam explore --threads 2
#   loop: the rounds a cluster runs (scripts/slurm/explore.sbatch), with 2 explore-work tasks of
#         1 thread run at once (the nodes), plan-min PLAN_MIN: explore --plan --results, then
#         explore-work --shard 1/2 and 2/2 in parallel, until no plan is written.
# Prints every wall time, the medians and their ratio, the rounds, the time in the drivers (the
# replays) and in the workers, and checks that both stored the same family tables (md5 of every
# row). Usage: bench/bench_explore_work.sh [build dir] [reps]   (env: N=10 SEEDS=2000 PLAN_MIN=16)
set -euo pipefail
B=${1:-build}
REPS=${2:-3}
N=${N:-10} SEEDS=${SEEDS:-2000} PLAN_MIN=${PLAN_MIN:-16}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
now() { date +%s.%N; }
dt() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.2f", b - a}'; }
tables() {
  for t in families family_keys family_points family_links family_members family_snapshots explored_vertices; do
    sqlite3 "$1" "SELECT * FROM $t ORDER BY rowid"
  done | md5sum | cut -c1-12
}
"$B/jamfam" enumerate --n "$N" --gamma 0,0.25 --seeds "0:$SEEDS" -c "$T/seed.sqlite" -q 2>/dev/null
"$B/jamfam" trace "$T/seed.sqlite" -q 2>/dev/null
: >"$T/t_one"; : >"$T/t_loop"; : >"$T/t_drv"; : >"$T/t_work"; : >"$T/rounds"
for _ in $(seq "$REPS"); do
  rm -f "$T/c.sqlite"*; cp "$T/seed.sqlite" "$T/c.sqlite"
  s=$(now); "$B/jamfam" explore "$T/c.sqlite" --threads 2 -q 2>/dev/null; e=$(now)
  dt "$s" "$e" >>"$T/t_one"; echo >>"$T/t_one"
  h_one=$(tables "$T/c.sqlite")
  rm -rf "$T/c.sqlite"* "$T/w"; mkdir "$T/w"; cp "$T/seed.sqlite" "$T/c.sqlite"
  drv=0 work=0 R=0
  s=$(now)
  while :; do
    R=$((R + 1))
    res=(); for f in "$T"/w/res-*.sqlite; do [ -e "$f" ] && res+=("$f"); done
    a=$(now)
    "$B/jamfam" explore "$T/c.sqlite" --threads 2 -q --plan "$T/w/plan-$R.jsonl" --plan-min "$PLAN_MIN" \
      ${res[@]+--results "${res[@]}"} 2>/dev/null
    b=$(now); drv=$(awk -v x="$drv" -v a="$a" -v b="$b" 'BEGIN {print x + b - a}')
    [ -s "$T/w/plan-$R.jsonl" ] || break
    for k in 1 2; do
      "$B/jamfam" explore-work "$T/w/plan-$R.jsonl" --shard $k/2 --out "$T/w/res-$R-$k.sqlite" --threads 1 -q &
    done
    wait
    c=$(now); work=$(awk -v x="$work" -v a="$b" -v b="$c" 'BEGIN {print x + b - a}')
  done
  e=$(now)
  dt "$s" "$e" >>"$T/t_loop"; echo >>"$T/t_loop"
  printf "%.2f\n" "$drv" >>"$T/t_drv"; printf "%.2f\n" "$work" >>"$T/t_work"; echo "$R" >>"$T/rounds"
  h_loop=$(tables "$T/c.sqlite")
  [ "$h_one" = "$h_loop" ] || { echo "N = $N: the rounds stored other family tables than one explore ($h_loop, $h_one)"; exit 1; }
done
m1=$(median <"$T/t_one") m2=$(median <"$T/t_loop")
echo "N = $N (gamma 0, 0.25 x $SEEDS seeds, $(sqlite3 "$T/c.sqlite" 'SELECT COUNT(*) FROM families') families): one explore (2 threads) $(tr '\n' ' ' <"$T/t_one")s; rounds of 2 explore-work tasks (plan-min $PLAN_MIN) $(tr '\n' ' ' <"$T/t_loop")s in $(tr '\n' ' ' <"$T/rounds")rounds, drivers $(tr '\n' ' ' <"$T/t_drv")s, workers $(tr '\n' ' ' <"$T/t_work")s; medians $m1 s / $m2 s = $(awk -v a="$m2" -v b="$m1" 'BEGIN {printf "%.2f", a / b}')x the time of one explore; family tables identical ($h_one)"
