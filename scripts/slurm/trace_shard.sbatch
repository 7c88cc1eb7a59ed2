#!/bin/bash
# One trace array task (TRACE_TASKS > 1): the packings of the merged catalogue whose id is
# k - 1 modulo TRACE_TASKS traced into their own file ($WORK/traces/trace-k.sqlite); the
# catalogue is only read. Resumable: a rerun traces only what the file lacks.
#SBATCH --job-name=jamfam-trace-shard
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
k=${SLURM_ARRAY_TASK_ID:?run as an array task (submit.sh)}
mkdir -p "$WORK/traces"
"$JAMFAM" trace "$WORK/n$N.sqlite" --shard "$k/$TRACE_TASKS" --out "$WORK/traces/trace-$k.sqlite" \
  --threads "${SLURM_CPUS_PER_TASK:-1}" -q
