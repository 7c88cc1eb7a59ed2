# The one place to edit for the SLURM recipe (scripts/slurm/, docs/cluster.md): what it
# computes and what it asks of the scheduler. submit.sh sources this file and passes the
# sbatch options on its command line (they override the #SBATCH defaults in the .sbatch
# files); every variable can also be set in the environment.
: "${JAMFAM:=$PWD/build/jamfam}"     # the executable (a path every node can read)
: "${WORK:=$PWD/slurm-run}"          # shards/, the merged catalogue, family tables, logs
: "${N:=32}"                         # disks
: "${GAMMAS:=0:0.5:0.1}"             # protocol 1 at these strains
: "${SEEDS:=0:1000000}"              # seed range A:B
: "${TASKS:=50}"                     # enumerate array tasks (= shards of the seed range)
: "${CPUS:=8}"                       # cores per task (--threads)
: "${PARTITION:=}"                   # empty: the cluster's default partition
: "${TIME_ENUMERATE:=02:00:00}"      # per array task
: "${TIME_MERGE:=00:30:00}"
: "${TRACE_TASKS:=1}"               # trace array tasks (trace --shard k/K); 1: one trace job
: "${TIME_TRACE:=04:00:00}"          # the trace job (with TRACE_TASKS > 1: each shard, and the merge)
: "${EXPLORE:=0}"                   # 1: close the family graph after the trace (explore.sbatch)
: "${TIME_EXPLORE:=04:00:00}"        # each explore job (with EXPLORE_TASKS > 1: each round's driver)
: "${EXPLORE_TASKS:=1}"             # explore-work array tasks per round; 1: one explore job
: "${EXPLORE_PLAN_MIN:=64}"          # a round's batch with fewer items than this: computed in the driver
: "${TIME_EXPLORE_WORK:=01:00:00}"   # per explore-work array task
: "${MEM_PER_CPU:=}"                 # e.g. 2G; empty: the cluster's default
export JAMFAM WORK N GAMMAS SEEDS TASKS CPUS TRACE_TASKS EXPLORE EXPLORE_TASKS EXPLORE_PLAN_MIN
export PARTITION MEM_PER_CPU TIME_EXPLORE TIME_EXPLORE_WORK
