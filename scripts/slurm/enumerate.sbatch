#!/bin/bash
# One array task of the recipe: protocol 1 over its block of the seed range (enumerate
# --shard k/K) into its own catalogue. Resumable: a resubmitted task skips the seeds its
# catalogue holds. Submitted by submit.sh (which sets the variables from config.sh).
#SBATCH --job-name=jamfam-enumerate
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
k=${SLURM_ARRAY_TASK_ID:?run as an array task (submit.sh)}
mkdir -p "$WORK/shards"
"$JAMFAM" enumerate --n "$N" --gamma "$GAMMAS" --seeds "$SEEDS" --shard "$k/$TASKS" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" -c "$WORK/shards/n$N-$k.sqlite" -q
touch "$WORK/shards/n$N-$k.done"
