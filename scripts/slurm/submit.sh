#!/bin/bash
# Submits the recipe: the enumerate job array, the merge after it (afterok), the trace after
# the merge; with TRACE_TASKS > 1 the trace array after the merge and the trace (its merge)
# after the array (afterany: what a failed shard lacks, the trace does itself); with EXPLORE=1
# the explore after the trace (afterok; with EXPLORE_TASKS > 1 it drives rounds of explore-work
# arrays itself, explore.sbatch). Prints the job ids ("array merge trace trace-array
# explore", "none" for a stage not submitted) on stdout.
#   scripts/slurm/submit.sh                 every task
#   scripts/slurm/submit.sh --tasks 3,7     only these tasks (a killed or failed task
#                                           resubmitted: it resumes), then merge and trace again
# Settings: scripts/slurm/config.sh (or the environment).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
export RECIPE="$here"
# shellcheck source=scripts/slurm/common.sh
source "$here/common.sh"
tasks="1-$TASKS"
if [ "${1:-}" = "--tasks" ]; then
  tasks=${2:?--tasks needs a list, e.g. 3,7}
  [[ $tasks =~ ^[0-9]+([-,][0-9]+)*$ ]] || { echo "submit.sh: --tasks '$tasks' is not a list like 3,7 or 2-4" >&2; exit 2; }
elif [ -n "${1:-}" ]; then
  echo "submit.sh: unknown argument '$1' (usage: submit.sh [--tasks LIST])" >&2; exit 2
fi
[ -x "$JAMFAM" ] || { echo "submit.sh: JAMFAM '$JAMFAM' is not an executable (build it: scripts/build.sh)" >&2; exit 2; }
[[ $TRACE_TASKS =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: TRACE_TASKS '$TRACE_TASKS' is not a positive integer" >&2; exit 2; }
[ "$EXPLORE" = 0 ] || [ "$EXPLORE" = 1 ] || { echo "submit.sh: EXPLORE must be 0 or 1, got '$EXPLORE'" >&2; exit 2; }
[[ $EXPLORE_TASKS =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: EXPLORE_TASKS '$EXPLORE_TASKS' is not a positive integer" >&2; exit 2; }
[[ $EXPLORE_PLAN_MIN =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: EXPLORE_PLAN_MIN '$EXPLORE_PLAN_MIN' is not a positive integer" >&2; exit 2; }
mkdir -p "$WORK/logs"
a=$(jamfam_sbatch --array="$tasks" --cpus-per-task="$CPUS" --time="$TIME_ENUMERATE" "$here/enumerate.sbatch")
m=$(jamfam_sbatch --dependency=afterok:"$a" --cpus-per-task=1 --time="$TIME_MERGE" "$here/merge.sbatch")
ts=none after="afterok:$m"
if [ "$TRACE_TASKS" -gt 1 ]; then
  ts=$(jamfam_sbatch --dependency=afterok:"$m" --array="1-$TRACE_TASKS" --cpus-per-task="$CPUS" \
    --time="$TIME_TRACE" "$here/trace_shard.sbatch")
  after="afterany:$ts"
fi
t=$(jamfam_sbatch --dependency="$after" --cpus-per-task="$CPUS" --time="$TIME_TRACE" "$here/trace.sbatch")
ex=none
if [ "$EXPLORE" = 1 ]; then
  # The first round (EXPLORE_TASKS > 1: each round's driver submits the next; explore.sbatch).
  ex=$(EXPLORE_ROUND=1 jamfam_sbatch --dependency=afterok:"$t" --cpus-per-task="$CPUS" --time="$TIME_EXPLORE" \
    "$here/explore.sbatch")
fi
echo "$a $m $t $ts $ex"
