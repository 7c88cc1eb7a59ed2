#!/bin/bash
# After the trace (EXPLORE=1, afterok): the family graph closed from the traced catalogue, then
# the family tables again ($WORK/families-n$N/). Resumable.
#  EXPLORE_TASKS = 1: `jamfam explore --threads CPUS` on this node.
#  EXPLORE_TASKS > 1: round EXPLORE_ROUND of explore across nodes (docs/cluster.md "Explore"):
#   explore with every results file so far and --plan; if it wrote a plan (a batch of at least
#   EXPLORE_PLAN_MIN items no results file holds), submit the explore_work.sbatch array over it
#   and, after that array (afterany: what a failed task lacks is planned again), the next round;
#   otherwise the graph is closed: the family tables. Each job appends its round to
#   $WORK/explore/rounds.txt. A round that plans exactly what the round before planned (every
#   task of that array failed) explores the rest here instead of looping.
#SBATCH --job-name=jamfam-explore
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
cat="$WORK/n$N.sqlite" cpus="${SLURM_CPUS_PER_TASK:-1}"
if [ "${EXPLORE_TASKS:-1}" -le 1 ]; then
  "$JAMFAM" explore "$cat" --threads "$cpus" -q
  "$JAMFAM" families "$cat" --no-plot --out "$WORK/families-n$N"
  exit 0
fi
# shellcheck source=scripts/slurm/common.sh
source "$RECIPE/common.sh"
R=${EXPLORE_ROUND:?EXPLORE_ROUND is set by submit.sh and by the round before}
d="$WORK/explore"
mkdir -p "$d"
res=()
for f in "$d"/results-*.sqlite; do [ -e "$f" ] && res+=("$f"); done
plan="$d/plan-$R.jsonl"
"$JAMFAM" explore "$cat" --threads "$cpus" -q --plan "$plan" --plan-min "$EXPLORE_PLAN_MIN" ${res[@]+--results "${res[@]}"}
if [ -s "$plan" ] && [ -e "$d/plan-$((R - 1)).jsonl" ] && cmp -s "$plan" "$d/plan-$((R - 1)).jsonl"; then
  echo "explore: round $R plans what round $((R - 1)) planned (its tasks computed none of it): the rest is explored here" >&2
  rm -f "$plan"
  "$JAMFAM" explore "$cat" --threads "$cpus" -q ${res[@]+--results "${res[@]}"}
fi
if [ ! -s "$plan" ]; then
  echo "round $R: job ${SLURM_JOB_ID:-?} closed the graph" >>"$d/rounds.txt"
  "$JAMFAM" families "$cat" --no-plot --out "$WORK/families-n$N"
  exit 0
fi
w=$(EXPLORE_ROUND=$R jamfam_sbatch --array="1-$EXPLORE_TASKS" --cpus-per-task="$CPUS" --time="$TIME_EXPLORE_WORK" \
  "$RECIPE/explore_work.sbatch")
next=$(EXPLORE_ROUND=$((R + 1)) jamfam_sbatch --dependency=afterany:"$w" --cpus-per-task="$CPUS" \
  --time="$TIME_EXPLORE" "$RECIPE/explore.sbatch")
echo "round $R: job ${SLURM_JOB_ID:-?} planned $(($(wc -l <"$plan") - 1)) items, work array $w, next job $next" >>"$d/rounds.txt"
