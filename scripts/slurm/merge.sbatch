#!/bin/bash
# After every enumerate task: the shards merged into one catalogue ($WORK/n$N.sqlite). Merging
# is all or nothing and merging again adds nothing, so a rerun after a resubmitted task is safe.
#SBATCH --job-name=jamfam-merge
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
shards=()
for k in $(seq 1 "$TASKS"); do
  [ -e "$WORK/shards/n$N-$k.done" ] || { echo "merge: task $k has not finished (resubmit it: submit.sh --tasks $k)" >&2; exit 1; }
  shards+=("$WORK/shards/n$N-$k.sqlite")
done
"$JAMFAM" merge "${shards[@]}" -o "$WORK/n$N.sqlite"
