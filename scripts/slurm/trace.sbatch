#!/bin/bash
# After the merge (TRACE_TASKS = 1) or after the trace array (TRACE_TASKS > 1, afterany): every
# family of the merged catalogue traced, taking each packing's trace from the shard files where
# they hold it (trace --merge: the same families and ids as one pass; what a killed or failed
# shard did not trace is traced here), then the family tables ($WORK/families-n$N/). Resumable.
#SBATCH --job-name=jamfam-trace
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
merge=()
if [ "$TRACE_TASKS" -gt 1 ]; then
  for k in $(seq 1 "$TRACE_TASKS"); do
    f="$WORK/traces/trace-$k.sqlite"
    if [ -e "$f" ]; then merge+=("$f"); else echo "trace: shard $k wrote nothing; its packings are traced here" >&2; fi
  done
fi
"$JAMFAM" trace "$WORK/n$N.sqlite" --threads "${SLURM_CPUS_PER_TASK:-1}" -q ${merge[@]+--merge "${merge[@]}"}
"$JAMFAM" families "$WORK/n$N.sqlite" --no-plot --out "$WORK/families-n$N"
