#!/bin/bash
# After the trace (EXPLORE=1, afterok): the family graph closed from the traced catalogue
# (`jamfam explore --threads CPUS`, on one node: each round's edges come from the families the
# rounds before it stored), then the family tables again ($WORK/families-n$N/). Resumable.
#SBATCH --job-name=jamfam-explore
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
"$JAMFAM" explore "$WORK/n$N.sqlite" --threads "${SLURM_CPUS_PER_TASK:-1}" -q
"$JAMFAM" families "$WORK/n$N.sqlite" --no-plot --out "$WORK/families-n$N"
