#!/bin/bash
# After the merge: every family of the merged catalogue traced (trace --threads, the same
# families for any count), then the family tables ($WORK/families-n$N/). Resumable.
#SBATCH --job-name=jamfam-trace
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
"$JAMFAM" trace "$WORK/n$N.sqlite" --threads "${SLURM_CPUS_PER_TASK:-1}" -q
"$JAMFAM" families "$WORK/n$N.sqlite" --no-plot --out "$WORK/families-n$N"
