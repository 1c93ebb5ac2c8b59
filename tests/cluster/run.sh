#!/usr/bin/env bash
# make test-cluster: the cluster path, for real. Brings up a one-node SLURM on this machine
# (Debian's slurm-wlm and munge, installed with apt-get when missing and we are root), runs a few
# smoke cases through snakemake-executor-plugin-slurm with the project's profile (profiles/slurm),
# checks the outputs and the resources each job asked for, and stops the daemons it started.
#
#   make test-cluster                      (CASES="case1 case2 ..." to choose the cases)
#
# Everything lives in a temporary folder (spool, state, logs, munge's socket, results) except the
# munge key (/etc/munge/munge.key, created by the package), Snakemake's .snakemake/ of the checkout,
# and /etc/slurm/slurm.conf: it must be there, not in $SLURM_CONF, because the executor plugin's job
# step (snakemake-executor-plugin-slurm-jobstep) removes every SLURM_* variable before it calls srun.
# A slurm.conf already there is moved aside and put back at the end.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
BIN=${BIN:-$ROOT/.venv/bin}
CASES=${CASES:-"cubic-const-av-g1.1-inviscid wendland_c2-asph-av-g1.1-inviscid erf-const-av-g1.1-inviscid"}
KEEP=${KEEP:-0}                       # KEEP=1 keeps the temporary folder
# TIME_LIMIT=1 also runs one quick-profile case under a 1-minute SLURM time limit: the job is
# stopped (SIGTERM, a checkpoint), Snakemake's next attempt resumes it, and it completes (~5 min).
TIME_LIMIT=${TIME_LIMIT:-0}
LIMIT_CASE=${LIMIT_CASE:-cubic-const-av-g1.1-inviscid}
say() { echo "test-cluster: $*"; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  if [ "$(id -u)" != 0 ]; then
    say "SKIPPED: slurmctld/munged are not installed and we are not root to apt-get install them"; exit 0
  fi
  say "installing slurm-wlm and munge (apt-get; a few minutes)"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null \
    || { apt-get update -q >/dev/null && apt-get install -y -q --no-install-recommends slurm-wlm munge >/dev/null; }
fi
if [ "$(id -u)" != 0 ]; then
  say "SKIPPED: the daemons need root (munged, slurmd)"; exit 0
fi

TMP=$(mktemp -d /tmp/lmcb-slurm.XXXXXX)
chmod 755 "$TMP"   # munged runs as the munge user
PIDS=()
CONF=/etc/slurm/slurm.conf
SAVED=""
cleanup() {
  local rc=$?
  for pid in "${PIDS[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${PIDS[@]}"; do for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done; done
  if [ -n "$SAVED" ]; then mv -f "$SAVED" "$CONF"; elif grep -q "^ClusterName=lmcb-test" "$CONF" 2>/dev/null; then rm -f "$CONF"; fi
  if [ "$KEEP" = 1 ] || [ $rc != 0 ]; then say "kept $TMP"; else rm -rf "$TMP"; fi
  exit $rc
}
trap cleanup EXIT

# munge: its own socket and pid file under $TMP, so that a munged already running is left alone.
if [ ! -s /etc/munge/munge.key ]; then
  mungekey --create --keyfile /etc/munge/munge.key && chown munge:munge /etc/munge/munge.key && chmod 600 /etc/munge/munge.key
fi
mkdir -p "$TMP"/munge && chown munge:munge "$TMP"/munge && chmod 755 "$TMP"/munge
runuser -u munge -- munged --socket "$TMP/munge/munge.socket" --pid-file "$TMP/munge/munged.pid" \
  --log-file "$TMP/munge/munged.log" --seed-file "$TMP/munge/munged.seed"
PIDS+=("$(cat "$TMP/munge/munged.pid")")

HOST=$(hostname -s)
MEM=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))   # half the machine's memory, MB
mkdir -p "$TMP"/{state,spool,log}
mkdir -p /etc/slurm
if [ -e "$CONF" ]; then SAVED=$TMP/slurm.conf.saved; cp -p "$CONF" "$SAVED"; fi
cat > "$CONF" <<CONF
ClusterName=lmcb-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$TMP/munge/munge.socket
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/log/slurmctld.log
SlurmdLogFile=$TMP/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ReturnToService=2
KillWait=30
MinJobAge=600
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=2 RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
cp "$CONF" "$TMP/slurm.conf"
slurmctld -c -f "$CONF"
for _ in $(seq 50); do [ -s "$TMP/slurmctld.pid" ] && break; sleep 0.2; done
PIDS+=("$(cat "$TMP/slurmctld.pid")")
slurmd -f "$CONF" -N "$HOST"
for _ in $(seq 50); do [ -s "$TMP/slurmd.pid" ] && break; sleep 0.2; done
PIDS+=("$(cat "$TMP/slurmd.pid")")
for _ in $(seq 60); do
  sinfo -h -o %t 2>/dev/null | grep -qx idle && break; sleep 1
done
sinfo -h -o "%P %t %c %m" | sed 's/^/test-cluster: sinfo: /'
sinfo -h -o %t | grep -qx idle || { say "FAILED: the node did not come up"; tail -20 "$TMP"/log/*.log; exit 1; }

# The run: the cases' datasets and database rows; run_case jobs go to SLURM, the rest stays local
# (localrule). sacct has no accounting database here: squeue tells the jobs' states.
TARGETS=()
for c in $CASES; do TARGETS+=("$TMP/results/smoke/$c/ingested.json"); done
say "snakemake ${#TARGETS[@]} smoke cases through profiles/slurm"
start=$(date +%s)
PATH="$BIN:$PATH" "$BIN/snakemake" "${TARGETS[@]}" --workflow-profile profiles/slurm \
  --config profile=smoke results="$TMP/results" --slurm-status-command squeue --verbose \
  > "$TMP/snakemake.log" 2>&1 || { say "FAILED: snakemake (log: $TMP/snakemake.log)"; tail -40 "$TMP/snakemake.log"; exit 1; }
say "snakemake finished in $(( $(date +%s) - start )) s"

fail=0
for c in $CASES; do
  d=$TMP/results/smoke/$c
  for f in record.json profiles.nc ingested.json run.log history.log; do
    [ -s "$d/$f" ] || { say "FAILED: missing $d/$f"; fail=1; }
  done
  grep -q '"status": "completed"' "$d/record.json" 2>/dev/null || { say "FAILED: $c did not complete"; fail=1; }
done
# Each case was one SLURM job asking for its profile's resources (workflow/resources.yaml), not 8 CPUs / 48 h.
calls=$(grep -c "sbatch call:" "$TMP/snakemake.log" || true)
[ "$calls" -eq "$(echo $CASES | wc -w)" ] || { say "FAILED: $calls sbatch calls for $(echo $CASES | wc -w) cases"; fail=1; }
grep "sbatch call:" "$TMP/snakemake.log" | sed 's/.*sbatch call: \(sbatch [^\\]*\).*/\1/' | cut -c1-400 | sed 's/^/test-cluster: /' | head -5
for c in $CASES; do
  want=$(PATH="$BIN:$PATH" lmcb job-resources "$c" --profile smoke)
  rt=$(sed -n 's/.*runtime=\([0-9]*\) min/\1/p' <<<"$want"); mem=$(sed -n 's/.*mem_mb=\([0-9]*\).*/\1/p' <<<"$want")
  line=$(grep "sbatch call:" "$TMP/snakemake.log" | grep -- "$c" || true)
  for want_arg in "-t $rt" "--mem $mem" "--cpus-per-task=1"; do
    grep -q -- "$want_arg" <<<"$line" || { say "FAILED: $c's sbatch call lacks '$want_arg'"; fail=1; }
  done
done
[ $fail = 0 ] && say "PASSED: ${#TARGETS[@]} smoke cases ran as SLURM jobs (outputs and resources checked)"

if [ "$TIME_LIMIT" = 1 ] && [ $fail = 0 ]; then
  say "a quick-profile case under a 1-minute time limit: killed by SLURM, resumed by the next attempt"
  start=$(date +%s)
  d=$TMP/results/quick/$LIMIT_CASE
  PATH="$BIN:$PATH" "$BIN/snakemake" "$d/record.json" --workflow-profile profiles/slurm \
    --config profile=quick results="$TMP/results" --slurm-status-command squeue --set-resources run_case:runtime=1 \
    > "$TMP/snakemake-limit.log" 2>&1 || { say "FAILED: snakemake (log: $TMP/snakemake-limit.log)"; tail -30 "$TMP/snakemake-limit.log"; exit 1; }
  legs=$(grep -c "^=== " "$d/history.log")
  resumed=$(grep -c "resumed from checkpoint" "$d/history.log" || true)
  say "finished in $(( $(date +%s) - start )) s: $legs legs, $resumed resumed from a checkpoint; $(tail -1 "$d/history.log")"
  grep -q '"status": "completed"' "$d/record.json" && [ "$legs" -ge 2 ] && [ "$resumed" -ge 1 ] \
    || { say "FAILED: the time-limited case did not resume to completion"; fail=1; }
  [ $fail = 0 ] && say "PASSED: a job stopped by its time limit resumed from its checkpoint"
fi
exit $fail
