#!/bin/bash
# Array task k of explore round EXPLORE_ROUND (EXPLORE_TASKS > 1, submitted by explore.sbatch):
# the plan's items k - 1 modulo EXPLORE_TASKS into their own results file
# (`jamfam explore-work --shard k/EXPLORE_TASKS`; the catalogue is not touched). Resumable.
#SBATCH --job-name=jamfam-explore-work
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
d="$WORK/explore" R=${EXPLORE_ROUND:?} k=${SLURM_ARRAY_TASK_ID:?}
"$JAMFAM" explore-work "$d/plan-$R.jsonl" --shard "$k/$EXPLORE_TASKS" --out "$d/results-$R-$k.sqlite" \
  --threads "${SLURM_CPUS_PER_TASK:-1}"
