#!/usr/bin/env bash
# The suite sharded on a real scheduler: a throw-away single-node Slurm cluster (Debian's
# slurmctld, slurmd and munge, started from this script, no systemd) runs a 4-task job array of
# `hilbench suite scenarios --shard auto`, then a job that depends on it (afterok) runs
# `hilbench merge`. The merged JSON must equal an unsharded `hilbench suite --json` byte for byte.
#
# Run as root (it installs the packages if missing and runs the daemons as root). Everything it
# starts lives under one mktemp directory and is stopped by PID at the end, pass or fail.
# It skips, saying so, only where the packages cannot be installed (not root, or no apt-get).
#
#   scripts/slurm-test.sh [HILBENCH_BINARY]   (default: target/release/hilbench, built if missing)
#
# Env: SLURM_TEST_TIMEOUT seconds per wait (default 300), SLURM_TEST_KEEP=1 keeps the directory.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)
TIMEOUT=${SLURM_TEST_TIMEOUT:-300}
SHARDS=4
export PATH="/usr/sbin:/usr/bin:/sbin:/bin:$PATH"
log() { printf '[slurm-test %s] %s\n' "$(date +%T)" "$*"; }

# --- packages -----------------------------------------------------------------------------
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null; then
        echo "note: slurmctld/slurmd/slurm-client/munge are missing and cannot be installed here" \
             "(needs root and apt-get); the Slurm test is skipped" >&2
        exit 0
    fi
    log "installing slurmctld slurmd slurm-client munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get -o DPkg::Lock::Timeout=300 update -qq
    apt-get -o DPkg::Lock::Timeout=300 install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge >/dev/null
fi
if [ "$(id -u)" != 0 ]; then
    echo "note: the Slurm test runs its daemons as root; skipped (not root)" >&2
    exit 0
fi

HILBENCH=${1:-$REPO/target/release/hilbench}
if [ ! -x "$HILBENCH" ]; then
    log "building $HILBENCH"
    cargo build --release --locked --bin hilbench
fi
HILBENCH=$(realpath "$HILBENCH")

# --- temp dir and cleanup -----------------------------------------------------------------
WORK=$(mktemp -d -t hilbench-slurm.XXXXXX)
chmod 0755 "$WORK"   # munged refuses a socket path that group or other can write
mkdir -p "$WORK"/{munge,state,spool,log,jobs}
chmod 0755 "$WORK/munge"
HOST=$(hostname -s)
export SLURM_CONF="$WORK/slurm.conf"
MUNGE_SOCK="$WORK/munge/munge.socket"
PIDS=()
RC=1
stop_pid() {  # TERM, up to 10 s, then KILL
    local pid=$1 i
    kill -0 "$pid" 2>/dev/null || return 0
    kill -TERM "$pid" 2>/dev/null || true
    for i in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
}
cleanup() {
    local i
    trap - EXIT INT TERM
    if [ "$RC" != 0 ]; then
        for f in "$WORK"/log/*.log "$WORK"/jobs/slurm-*.out; do
            [ -f "$f" ] || continue
            echo "----- tail $f"; tail -n 30 "$f"
        done
    fi
    # slurmstepd of finished jobs (not our children) hold sockets in the spool until they exit
    for i in $(seq 1 100); do
        [ -z "$(find "$WORK/spool" -type s 2>/dev/null)" ] && break
        sleep 0.1
    done
    for ((i=${#PIDS[@]}-1; i>=0; i--)); do stop_pid "${PIDS[i]}"; done
    if [ "${SLURM_TEST_KEEP:-0}" = 1 ]; then log "kept $WORK"; else rm -rf "$WORK"; fi
    exit "$RC"
}
trap cleanup EXIT
trap 'RC=130; exit 130' INT TERM
wait_for() {  # wait_for WHAT CMD...: poll until CMD succeeds, failing fast if a daemon died
    local what=$1; shift
    local deadline=$(( $(date +%s) + TIMEOUT )) p
    until "$@" >/dev/null 2>&1; do
        for p in "${PIDS[@]}"; do
            kill -0 "$p" 2>/dev/null || { log "a daemon (pid $p) exited while waiting for $what"; return 1; }
        done
        [ "$(date +%s)" -lt "$deadline" ] || { log "timeout waiting for $what"; return 1; }
        sleep 0.2
    done
}

# --- munge, slurmctld, slurmd ---------------------------------------------------------------
mungekey --create --keyfile="$WORK/munge/munge.key" 2>/dev/null \
    || dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 0600 "$WORK/munge/munge.key"
munged --foreground --key-file="$WORK/munge/munge.key" --socket="$MUNGE_SOCK" \
    --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/munged.seed" \
    --log-file="$WORK/log/munged.log" >>"$WORK/log/munged.log" 2>&1 &
PIDS+=("$!")
wait_for munged bash -c "munge -n -S '$MUNGE_SOCK' | unmunge -S '$MUNGE_SOCK'"
CPUS=$(slurmd -C | sed -n 's/.*CPUs=\([0-9]*\).*/\1/p' | head -n1)
CPUS=${CPUS:-$(nproc)}
cat >"$SLURM_CONF" <<EOF
ClusterName=hilbench-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=${SLURM_TEST_CTLD_PORT:-6817}
SlurmdPort=${SLURM_TEST_SLURMD_PORT:-6818}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCK
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
SwitchType=switch/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0
MailProg=/bin/true
ReturnToService=2
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=1000 State=UNKNOWN
PartitionName=ci Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" >>"$WORK/log/slurmctld.stderr.log" 2>&1 &
PIDS+=("$!")
wait_for slurmctld scontrol ping
slurmd -D -f "$SLURM_CONF" >>"$WORK/log/slurmd.stderr.log" 2>&1 &
PIDS+=("$!")
node_idle() { sinfo -h -N -n "$HOST" -o '%T' | grep -qx idle; }
wait_for "node $HOST idle" node_idle
log "cluster up: $(sinfo -h -N -o '%N %P %T %c CPUs')"

# --- the sharded suite as a job array, the merge as a dependent job -------------------------
# The job scripts are what docs/scaling.md gives a lab, with this checkout's binary and paths.
JOBS="$WORK/jobs"
cat >"$JOBS/shard.sbatch" <<EOF
#!/bin/bash
#SBATCH --job-name=hilbench-shard
#SBATCH --array=1-$SHARDS
#SBATCH --cpus-per-task=1
#SBATCH --output=$JOBS/slurm-%A_%a.out
cd "$REPO"
exec "$HILBENCH" suite scenarios --shard auto --baseline scenarios/baseline.json \\
    --json "$JOBS/shard-\$SLURM_ARRAY_TASK_ID.json" -q
EOF
AID=$(sbatch --parsable "$JOBS/shard.sbatch")
AID=${AID%%;*}
cat >"$JOBS/merge.sbatch" <<EOF
#!/bin/bash
#SBATCH --job-name=hilbench-merge
#SBATCH --output=$JOBS/slurm-merge-%j.out
cd "$REPO"
exec "$HILBENCH" merge "$JOBS/suite.json" $(for k in $(seq 1 $SHARDS); do printf '"%s" ' "$JOBS/shard-$k.json"; done) \\
    --baseline scenarios/baseline.json --junit "$JOBS/suite.xml"
EOF
MID=$(sbatch --parsable --dependency="afterok:$AID" "$JOBS/merge.sbatch")
MID=${MID%%;*}
log "submitted array $AID (tasks 1-$SHARDS) and merge $MID (afterok:$AID)"

# The unsharded run to compare with, meanwhile, outside Slurm.
"$HILBENCH" suite scenarios --json "$JOBS/unsharded.json" -q >/dev/null || [ $? -eq 3 ]

jobs_done() {
    local states
    states=$(squeue -h -t all -j "$AID,$MID" -o '%T' 2>/dev/null) || return 1
    ! grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING|SUSPENDED|REQUEUE' <<<"$states"
}
wait_for "jobs $AID,$MID" jobs_done

# --- checks ---------------------------------------------------------------------------------
fail=0
states=$(squeue -h -t all -j "$AID,$MID" -o '%i %T')
echo "$states"
if [ "$(grep -c ' COMPLETED$' <<<"$states")" -ne $((SHARDS + 1)) ]; then
    log "FAIL: expected $SHARDS array tasks and the merge COMPLETED"; fail=1
fi
for k in $(seq 1 $SHARDS); do
    [ -s "$JOBS/shard-$k.json" ] || { log "FAIL: shard $k wrote no JSON"; fail=1; }
    if ! grep -q "^shard $k/$SHARDS (Slurm array task $k of 1..=$SHARDS)" "$JOBS"/slurm-"${AID}"_"$k".out; then
        log "FAIL: task $k did not report shard $k/$SHARDS from Slurm"; fail=1
    fi
done
if cmp -s "$JOBS/suite.json" "$JOBS/unsharded.json"; then
    log "merged JSON equals the unsharded run byte for byte ($(wc -c <"$JOBS/suite.json") bytes)"
else
    log "FAIL: merged JSON differs from the unsharded run"; fail=1
fi
[ -s "$JOBS/suite.xml" ] || { log "FAIL: the merge wrote no JUnit"; fail=1; }
[ "$fail" = 0 ] && RC=0
if [ "$RC" = 0 ]; then log PASS; else log FAIL; fi
