#!/usr/bin/env bash
# A real Slurm test: start a one-node Slurm cluster on this machine (Debian's munge,
# slurmctld and slurmd, as root, state and logs in a temporary directory), submit a tiny
# three-case study with `dfibsph study --slurm --submit`, requeue one running task from
# outside (`scontrol requeue`) and warn another as its time limit would (SIGTERM to its
# batch shell, as `--signal=B:TERM@S` does, after which it checkpoints and requeues
# itself), check from both cases' logs that they resumed from their checkpoints, wait
# for the array to end, collect, and compare study.csv with the same study run here
# without Slurm (every column but wall_seconds identical). It stops the daemons it
# started. When Slurm cannot start it fails, naming the reason; it never passes without
# having run the study on Slurm.
#
# Needs root and `apt-get install slurmctld slurmd slurm-client munge` (.ci/run does both).
# Takes about two to four minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

fail() {
    echo "slurm-test: FAILED: $*" >&2
    exit 1
}

[ "$(id -u)" = 0 ] || fail "must run as root (slurmd starts the jobs)"
for c in munged slurmctld slurmd sbatch squeue sinfo scontrol scancel; do
    command -v "$c" >/dev/null || fail "$c not found: apt-get install slurmctld slurmd slurm-client munge"
done

# DFIBSPH_BIN: an already built binary of this checkout (.ci/run passes the one its test
# build made); else build it here
if [ -n "${DFIBSPH_BIN:-}" ]; then
    bin=$(realpath "$DFIBSPH_BIN")
else
    cargo build --release -p dfibsph-cli >&2
    bin=$(realpath "${CARGO_TARGET_DIR:-target}/release/dfibsph")
fi
[ -x "$bin" ] || fail "no dfibsph binary at $bin"

t=$(mktemp -d /tmp/dfibsph-slurm-test.XXXXXX)
chmod 755 "$t"
pids=()
cleanup() {
    local p
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
    if [ "${keep:-0}" = 1 ]; then
        echo "slurm-test: kept $t" >&2
    else
        rm -rf "$t"
    fi
}
trap cleanup EXIT
show_logs() {
    local f
    for f in "$t"/*.out "$t"/munge/munged.log "$t"/slurmctld.log "$t"/slurmd.log "$t"/out/slurm/logs/*; do
        [ -f "$f" ] && { echo "=== $f" >&2; tail -n 30 "$f" >&2; }
    done
    true
}
die() {
    show_logs
    keep=1
    fail "$*"
}

host=$(hostname -s)
mkdir -p "$t/munge" "$t/state" "$t/spool"
chmod 700 "$t/munge"

# munge, with its own key and socket
dd if=/dev/urandom of="$t/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$t/munge/munge.key"
munged --foreground --force --key-file="$t/munge/munge.key" \
    --socket="$t/munge/munge.socket" --pid-file="$t/munge/munged.pid" \
    --log-file="$t/munge/munged.log" --seed-file="$t/munge/munged.seed" >"$t/munged.out" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$t/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$t/munge/munge.socket" ] || die "munged did not start: $(cat "$t/munge/munged.log" 2>/dev/null)"

node=$(slurmd -C | head -n 1)
case "$node" in NodeName=*) ;; *) die "slurmd -C printed no node line: $node" ;; esac
node=$(echo "$node" | sed 's/ UpTime=.*//')
cat >"$t/slurm.conf" <<EOF
ClusterName=dfibsphtest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$t/munge/munge.socket,cred_expire=10
StateSaveLocation=$t/state
SlurmdSpoolDir=$t/spool
SlurmctldPidFile=$t/slurmctld.pid
SlurmdPidFile=$t/slurmd.pid
SlurmctldLogFile=$t/slurmctld.log
SlurmdLogFile=$t/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
KillWait=15
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$t/slurm.conf"

slurmctld -D -i -f "$SLURM_CONF" >"$t/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" >"$t/slurmd.out" 2>&1 &
pids+=($!)

idle=""
for _ in $(seq 60); do
    idle=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
    [ "$idle" = idle ] && break
    sleep 1
done
[ "$idle" = idle ] || die "the node did not become idle in 60 s (sinfo: ${idle:-no answer})"
echo "slurm-test: node $host is idle" >&2

# the tiny study: three cases of a few seconds each on one core
mkdir -p "$t/study"
cp "$repo/crates/dfibsph/tests/data/tiny-study-base.toml" "$t/study/base.toml"
cat >"$t/study/study.toml" <<'EOF'
[study]
name = "slurm-test"
base_case = "base.toml"
samples_per_period = 50
[grid]
keulegan_carpenter = [1, 1.5, 2]
submergence = [0.5]
[overrides.run]
periods = 0.6
[slurm]
partition = "debug"
time = "10:00"
signal_seconds = 60
sbatch = ["--mem=500M"]
setup = ["echo setup line ran"]
EOF
out="$t/out"
cd "$t"
submitted=$("$bin" study study/study.toml --out "$out" --slurm --submit --threads 1) \
    || die "dfibsph study --slurm --submit failed"
echo "$submitted" >&2
job=$(echo "$submitted" | sed -n 's/^submitted job \([0-9]*\).*/\1/p')
[ -n "$job" ] || die "no job id in: $submitted"
grep -q '^#SBATCH --array=0-2$' "$out/slurm/study.sbatch" || die "the script has no array of 3 tasks"
grep -q '^#SBATCH --signal=B:TERM@60$' "$out/slurm/study.sbatch" || die "the script has no --signal"

# the local run of the same study, meanwhile
"$bin" study study/study.toml --out "$t/local" --threads 1 >/dev/null 2>"$t/local.log" &
local_pid=$!

# wait until case NAME has a checkpoint but no summary; then do ACTION to its task
interrupt() {
    local name=$1 task=$2 action=$3
    local dir="$out/runs/$name"
    for _ in $(seq 600); do
        if [ -f "$dir/checkpoint.bin" ] && [ ! -f "$dir/summary.json" ]; then
            echo "slurm-test: $action ${job}_$task ($name) at $(date +%T)" >&2
            case $action in
                requeue) scontrol requeue "${job}_$task" || die "scontrol requeue ${job}_$task failed" ;;
                warn) scancel --batch --signal=TERM "${job}_$task" || die "scancel --batch ${job}_$task failed" ;;
            esac
            return 0
        fi
        [ -f "$dir/summary.json" ] && die "$name finished before it could be interrupted"
        sleep 0.1
    done
    die "$name never wrote a checkpoint"
}
interrupt kc1-h0.5 0 requeue
interrupt kc1.5-h0.5 1 warn

# wait for the array to end. A requeued task waits for its begin time (cred_expire + 1
# s after the requeue); one still waiting after 8 s is released here. Never sooner: a
# task started again within the second of its requeue is refused by slurmd ("Job
# credential revoked") and ends without running.
declare -A waiting=()
for _ in $(seq 240); do
    left=$(squeue -h -j "$job" -o '%i %T %r' 2>/dev/null || true)
    [ -z "$left" ] && break
    for id in $(echo "$left" | awk '$3 == "BeginTime" {print $1}'); do
        waiting[$id]=$(( ${waiting[$id]:-0} + 1 ))
        if [ "${waiting[$id]}" -ge 8 ]; then
            scontrol update JobId="$id" StartTime=now 2>/dev/null || true
            waiting[$id]=0
        fi
    done
    sleep 1
done
[ -z "$left" ] || die "the array did not end in 240 s: $left"
echo "slurm-test: the array has ended" >&2

for name in kc1-h0.5 kc1.5-h0.5; do
    log="$out/slurm/logs/$name.log"
    grep -q "resumed from its checkpoint at step" "$log" \
        || die "$name: its log does not say it resumed from its checkpoint"
    grep -q "stopped at step" "$log" || die "$name: its log does not say it checkpointed"
done
grep -q "requeueing" "$out/slurm/logs/kc1.5-h0.5.log" \
    || die "kc1.5-h0.5: the warned task did not requeue itself"
grep -q "setup line ran" "$out/slurm/logs/kc2-h0.5.log" || die "the setup line did not run"

"$bin" study study/study.toml --out "$out" --collect >/dev/null \
    || die "dfibsph study --collect failed"
wait "$local_pid" || { cat "$t/local.log" >&2; die "the local run failed"; }

# every column but wall_seconds identical
col=$(head -n 1 "$out/study.csv" | tr ',' '\n' | grep -nx wall_seconds | cut -d: -f1)
[ -n "$col" ] || die "study.csv has no wall_seconds column"
without_wall_time() { awk -F, -v c="$col" 'BEGIN {OFS = ","} {$c = ""; print}' "$1"; }
without_wall_time "$out/study.csv" >"$t/slurm.csv"
without_wall_time "$t/local/study.csv" >"$t/local.csv"
[ "$(wc -l <"$t/slurm.csv")" = 4 ] || die "study.csv does not have 3 rows"
if ! cmp "$t/slurm.csv" "$t/local.csv"; then
    diff "$t/slurm.csv" "$t/local.csv" >&2 || true
    die "study.csv on Slurm differs from the local run"
fi
grep -c ',ok,' "$t/slurm.csv" | grep -q '^3$' || die "not every case finished ok: $(cat "$t/slurm.csv")"
echo "slurm-test: ok: 3 cases on Slurm (one requeued, one warned before its time limit) match the local run" >&2
