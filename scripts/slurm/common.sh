# shellcheck shell=bash
# Sourced by submit.sh and by the jobs that submit jobs (explore.sbatch): the settings
# (config.sh) and jamfam_sbatch, which submits with the recipe's common options and prints the
# job id. RECIPE is this directory (exported: inside a job, SLURM runs a copy of the batch
# script, so the job cannot find its siblings from $0).
# shellcheck source=scripts/slurm/config.sh
source "$RECIPE/config.sh"
jamfam_sbatch() {  # jamfam_sbatch SBATCH-ARGS... FILE: prints the job id
  local o=(--parsable --export=ALL --chdir="$WORK/logs") id
  [ -n "$PARTITION" ] && o+=(--partition="$PARTITION")
  [ -n "$MEM_PER_CPU" ] && o+=(--mem-per-cpu="$MEM_PER_CPU")
  id=$(sbatch "${o[@]}" "$@") || return 1
  echo "${id%%;*}"
}
