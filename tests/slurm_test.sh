#!/usr/bin/env bash
# The SLURM recipe (scripts/slurm/) on a real one-node SLURM (CTest label `cluster`; issue 18).
# Installs slurm-wlm and munge if missing (scripts/install-deps.sh --cluster), starts munged,
# slurmctld and slurmd as root in a scratch directory (proctrack/linuxproc, task/none, one
# node with this machine's cores, one partition), submits the recipe unchanged apart from its
# sizes (config.sh variables: N = 6, 4 array tasks, then merge, then 2 trace shards and their
# merge, then explore in rounds of 2 explore-work array tasks, each round's driver job
# submitting the next), waits (bounded), and compares with one local run: the same catalogue
# content (export, every seed's hit) and family tables. Then a second run in which one array
# task is cancelled mid-run (scancel) and resubmitted (submit.sh --tasks k): compared again;
# then that task resubmitted once more (enumerate, merge, trace and explore again add
# nothing): compared again. Every daemon it started is stopped by pid on exit; if they cannot
# start, it fails with their logs (never a silent skip).
#   tests/slurm_test.sh JAMFAM_EXECUTABLE
set -u
J="$(realpath "${1:?usage: slurm_test.sh path/to/jamfam}")"
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
T=$(mktemp -d /tmp/jamfam_slurm.XXXXXX)
pids=()
fail() {
  echo "FAIL: $*"
  for f in "$T"/log/*.log; do [ -e "$f" ] && { echo "--- $f"; tail -n 30 "$f"; }; done
  exit 1
}
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
  # Anything else still running from the scratch directory (a job step the daemons left).
  for _ in $(seq 50); do pgrep -f "$T" > /dev/null || break; sleep 0.1; done
  pkill -9 -f "$T" 2>/dev/null
  rm -rf "$T"
}
trap cleanup EXIT
[ "$(id -u)" -eq 0 ] || fail "the one-node SLURM needs root to start munged, slurmctld and slurmd (uid $(id -u))"
"$ROOT/scripts/install-deps.sh" --cluster > "$T/install.log" 2>&1 || { cat "$T/install.log"; fail "install-deps.sh --cluster"; }
mkdir -p "$T"/{log,munge,state,spool}
chmod 700 "$T/munge"
# munged with its own key and socket.
mungekey --create --keyfile="$T/munge/munge.key" --force 2>"$T/log/mungekey.log" || fail "mungekey"
chmod 400 "$T/munge/munge.key"
munged -F --key-file="$T/munge/munge.key" --socket="$T/munge/munge.socket" --pid-file="$T/munge/munged.pid" \
  --log-file="$T/log/munged.log" --seed-file="$T/munge/munged.seed" --force > "$T/log/munged.out.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$T/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$T/munge/munge.socket" ] || fail "munged did not start"
# Free ports for slurmctld and slurmd.
read -r P1 P2 < <(/usr/bin/python3 -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
H=$(hostname -s)
export SLURM_CONF="$T/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=jamfamtest
SlurmctldHost=$H(127.0.0.1)
SlurmctldPort=$P1
SlurmdPort=$P2
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/log/slurmctld.log
SlurmdLogFile=$T/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
MinJobAge=600
NodeName=$H NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$H Default=YES MaxTime=INFINITE State=UP
CONF
slurmctld -D -f "$SLURM_CONF" > "$T/log/slurmctld.out.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$T/log/slurmd.out.log" 2>&1 &
pids+=($!)
ok=0
for _ in $(seq 120); do
  if sinfo -h -o '%t' 2>/dev/null | grep -Eq '^(idle|mix|alloc)'; then ok=1; break; fi
  sleep 0.5
done
[ $ok -eq 1 ] || fail "the node did not come up (sinfo: $(sinfo 2>&1 | tr '\n' ' '))"
echo "slurm: node up ($(sinfo -h -o '%n %c CPUs %t'))"

# The recipe's sizes for the test (config.sh reads them from the environment).
# Each task is a few seconds of protocol 1 (N = 6, 2 gammas x 5000 seeds), long enough to be
# cancelled mid-run.
export JAMFAM="$J" N=6 GAMMAS=0,0.25 SEEDS=0:20000 TASKS=4 CPUS=1 PARTITION=test TRACE_TASKS=2 EXPLORE=1
export EXPLORE_TASKS=2 EXPLORE_PLAN_MIN=4
export TIME_ENUMERATE=00:10:00 TIME_MERGE=00:10:00 TIME_TRACE=00:10:00 TIME_EXPLORE=00:10:00 TIME_EXPLORE_WORK=00:10:00
wait_jobs() {  # wait_jobs TIMEOUT_S ids...: until none is queued or running
  local limit=$1; shift
  local t0=$SECONDS
  while [ $((SECONDS - t0)) -lt "$limit" ]; do
    [ -z "$(squeue -h -j "$(IFS=,; echo "$*")" 2>/dev/null)" ] && return 0
    sleep 1
  done
  fail "jobs $* still queued after ${limit} s: $(squeue 2>&1 | tr '\n' ' ')"
}
job_state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' '; }
run_completes() {  # run_completes LABEL ids...: they finish (bounded) and every one (each array task) COMPLETED
  local label=$1; shift
  wait_jobs 600 "$@"
  for j in "$@"; do
    [ "$(job_state "$j")" = "JobState=COMPLETED " ] || fail "$label: job $j ended $(job_state "$j")"
  done
}
explore_rounds_complete() {  # explore_rounds_complete LABEL FROM: the rounds the explore job drove after line FROM of
  # rounds.txt (each submits the next) end with "closed" (bounded); every job they name COMPLETED
  local label=$1 from=$2 t0=$SECONDS f="$WORK/explore/rounds.txt"
  until [ -e "$f" ] && tail -n +"$((from + 1))" "$f" | grep -q "closed the graph"; do
    [ $((SECONDS - t0)) -lt 900 ] || fail "$label: explore rounds did not close: $(cat "$f" 2>&1)"
    sleep 1
  done
  local ids
  ids=$(tail -n +"$((from + 1))" "$f" | grep -Eo "(job|array) [0-9]+" | grep -Eo "[0-9]+$" | sort -u)
  # shellcheck disable=SC2086
  run_completes "$label (explore rounds)" $ids
}
hits_of() {  # every seed's outcome: gamma, seed, the packing's key and phi_J (not its row id)
  sqlite3 "$1" "SELECT h.gamma, h.seed, p.network_key, printf('%.17g', p.phi) FROM hits h
                JOIN packings p USING (packing_id) ORDER BY h.gamma, h.seed"
}
compare() {  # compare WORK: its catalogue (packings and every seed's hit) and family tables against the local run's
  local w=$1
  "$J" export "$w/n6.sqlite" -o "$w/export.jsonl" 2>/dev/null || fail "export of $w"
  cmp -s "$T/local/export.jsonl" "$w/export.jsonl" || fail "$w: the packings differ from the local run's"
  hits_of "$w/n6.sqlite" > "$w/hits.txt" || fail "hits of $w"
  [ -s "$w/hits.txt" ] || fail "$w: no hits"
  cmp -s "$T/local/hits.txt" "$w/hits.txt" || fail "$w: the seeds' hits differ from the local run's"
  for f in families.csv points.csv links.csv; do
    cmp -s "$T/local/families-n6/$f" "$w/families-n6/$f" || fail "$w: $f differs from the local run"
  done
}
# One local run, the reference (the same seeds, unsharded).
mkdir -p "$T/local"
"$J" enumerate --n 6 --gamma "$GAMMAS" --seeds "$SEEDS" -c "$T/local/n6.sqlite" -q 2>/dev/null || fail "local enumerate"
"$J" trace "$T/local/n6.sqlite" -q 2>/dev/null || fail "local trace"
"$J" explore "$T/local/n6.sqlite" -q 2>/dev/null || fail "local explore"
"$J" families "$T/local/n6.sqlite" --no-plot --out "$T/local/families-n6" 2>/dev/null || fail "local families"
"$J" export "$T/local/n6.sqlite" -o "$T/local/export.jsonl" 2>/dev/null || fail "local export"
hits_of "$T/local/n6.sqlite" > "$T/local/hits.txt" || fail "local hits"

# 1. The recipe as a user submits it.
export WORK="$T/run1"
read -r A M TR TS EX < <("$ROOT/scripts/slurm/submit.sh") || fail "submit.sh"
echo "slurm: run 1 submitted: array $A, merge $M, trace array $TS, trace $TR, explore $EX"
run_completes "run 1" "$A" "$M" "$TS" "$TR" "$EX"
explore_rounds_complete "run 1" 0
planned=$(grep -c "work array" "$WORK/explore/rounds.txt" || true)
[ "$planned" -ge 2 ] || fail "run 1: explore ran $planned explore-work arrays (wanted rounds across nodes): $(cat "$WORK/explore/rounds.txt")"
[ -s "$WORK/traces/trace-1.sqlite" ] && [ -s "$WORK/traces/trace-2.sqlite" ] || fail "run 1: no trace shard files"
grep -Eq "[1-9][0-9]* of those traces taken from 2 shard files, 0 traced here" "$WORK/logs/slurm-jamfam-trace-$TR.out" ||
  fail "run 1: the trace did not take its families from the 2 shards: $(cat "$WORK/logs/slurm-jamfam-trace-$TR.out")"
compare "$T/run1"
echo "slurm: run 1 (4 tasks, merge, 2 trace shards, their merge, explore in $planned rounds of 2 explore-work tasks) equals the local run"

# 2. One array task cancelled mid-run, then resubmitted: the same result.
export WORK="$T/run2"
read -r A M TR TS EX < <("$ROOT/scripts/slurm/submit.sh") || fail "submit.sh (run 2)"
k=2
t0=$SECONDS
until squeue -h -j "${A}_$k" -o '%T' 2>/dev/null | grep -q RUNNING; do
  [ $((SECONDS - t0)) -lt 300 ] || fail "task $k never ran"
  sleep 0.2
done
sleep 2  # mid-run: it has committed some of its seeds
scancel "${A}_$k" || fail "scancel ${A}_$k"
# The other tasks finish; merge and trace then wait on a dependency that can never hold.
t0=$SECONDS
while squeue -h -j "$A" 2>/dev/null | grep -q .; do
  [ $((SECONDS - t0)) -lt 600 ] || fail "run 2: the array did not finish"
  sleep 1
done
[ ! -e "$WORK/shards/n6-$k.done" ] || fail "run 2: task $k finished before it was cancelled (no mid-run cancel tested)"
held=$(sqlite3 "$WORK/shards/n6-$k.sqlite" 'SELECT COUNT(*) FROM hits' 2>/dev/null || echo 0)
scancel "$M" "$TS" "$TR" "$EX"
echo "slurm: run 2: task $k cancelled mid-run with $held seeds committed; resubmitting it"
read -r A2 M2 TR2 TS2 EX2 < <("$ROOT/scripts/slurm/submit.sh" --tasks "$k") || fail "submit.sh --tasks $k"
run_completes "run 2" "$A2" "$M2" "$TS2" "$TR2" "$EX2"
explore_rounds_complete "run 2" 0
compare "$T/run2"
echo "slurm: run 2 (task $k cancelled and resubmitted) equals the local run"
# 3. The same task resubmitted once more: enumerate, merge and trace again add nothing.
lines=$(wc -l <"$WORK/explore/rounds.txt")
read -r A3 M3 TR3 TS3 EX3 < <("$ROOT/scripts/slurm/submit.sh" --tasks "$k") || fail "submit.sh --tasks $k (run 3)"
run_completes "run 3" "$A3" "$M3" "$TS3" "$TR3" "$EX3"
explore_rounds_complete "run 3" "$lines"
# Every item is in the results files: the explore closes in its first round, planning nothing.
[ "$(tail -n +"$((lines + 1))" "$WORK/explore/rounds.txt" | wc -l)" -eq 1 ] ||
  fail "run 3: explore planned again: $(tail -n +"$((lines + 1))" "$WORK/explore/rounds.txt")"
compare "$T/run2"
runs=$(sqlite3 "$WORK/n6.sqlite" 'SELECT COUNT(*) FROM runs')
echo "slurm: run 3 (task $k resubmitted again: $runs runs merged) equals the local run"
echo "slurm: PASS"
