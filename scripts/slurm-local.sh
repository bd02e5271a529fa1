#!/usr/bin/env bash
# Runs examples/slurm/ under a real single-node Slurm on this machine and
# checks that the merged table is byte for byte the table of a local
# `railwear sweep` (`make slurm-check`; not part of `make test`).
#
# As root on Debian/Ubuntu: installs slurm-wlm and munge if missing (through
# scripts/install-deps.sh), creates /etc/munge/munge.key if absent, starts
# its own munged, slurmctld and slurmd with everything (configuration,
# state, spool, logs, munge socket, job output) under $RAILWEAR_SLURM_DIR,
# then
#   1. submits examples/slurm/sweep.sbatch as an array of N tasks over the
#      study and examples/slurm/merge.sbatch after it (afterok), and compares
#      the merged table.csv with a local run's (`cmp`);
#   2. the resubmission story: a slower copy of the study as an array, one
#      task cancelled (scancel) once it has recorded a case, that index
#      resubmitted alone, merged and compared the same way;
# prints PASS or FAIL and exits non-zero on failure. A trap cancels the jobs
# and stops the daemons it started, and removes $RAILWEAR_SLURM_DIR when
# the check passes (it is kept, logs and all, when it fails).
#
# The configuration is not written to /etc/slurm/slurm.conf: every Slurm
# command and daemon here gets it through SLURM_CONF, so a machine's own
# Slurm configuration (if any) is neither read nor overwritten and nothing
# outside $RAILWEAR_SLURM_DIR changes apart from the installed packages and a
# munge key that was missing. It works in a container without systemd or
# cgroups: proctrack/linuxproc, task/none, jobacct_gather/none.
#
# Environment:
#   RAILWEAR              the railwear binary [railwear on PATH, else
#                         target/release/railwear]; the jobs get it on PATH
#   RAILWEAR_SLURM_DIR    working directory [/tmp/railwear-slurm]
#   RAILWEAR_SLURM_STUDY  the study [studies/sweep-test.toml]
#   RAILWEAR_SLURM_SHARDS array size N [3]
#   RAILWEAR_SLURM_CPUS   --cpus-per-task [the script's own 4 if the node has
#                         4 CPUs or more, else 1]
#   RAILWEAR_SLURM_THROTTLE  array tasks running at once (--array=1-N%T) [1]
#   RAILWEAR_SLURM_RESUBMIT  0 skips step 2 [1]
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

WORK=${RAILWEAR_SLURM_DIR:-/tmp/railwear-slurm}
STUDY=$ROOT/${RAILWEAR_SLURM_STUDY:-studies/sweep-test.toml}
SHARDS=${RAILWEAR_SLURM_SHARDS:-3}
THROTTLE=${RAILWEAR_SLURM_THROTTLE:-1}
RESUBMIT=${RAILWEAR_SLURM_RESUBMIT:-1}
TIMEOUT=600 # seconds to wait for any one thing

say() { echo "slurm-local: $*"; }
die() { echo "slurm-local: error: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "run as root (it installs packages and starts slurmd, which runs jobs as their users)"
[ -f "$STUDY" ] || die "no study $STUDY"

# The binary, resolved before PATH changes.
if [ -n "${RAILWEAR:-}" ]; then
    BIN=$(command -v "$RAILWEAR" || true)
elif command -v railwear >/dev/null; then
    BIN=$(command -v railwear)
else
    BIN=$ROOT/target/release/railwear
fi
[ -n "$BIN" ] && [ -x "$BIN" ] || die "no railwear binary (${RAILWEAR:-$ROOT/target/release/railwear}); build it with cargo build --release -p railwear-cli or set RAILWEAR"
BIN=$(readlink -f "$BIN")

./scripts/install-deps.sh slurm-wlm munge

if pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null; then
    # Left over from an earlier run of this script? Its pid files say.
    for pidfile in "$WORK"/run/slurmd.pid "$WORK"/run/slurmctld.pid "$WORK"/munge/munged.pid; do
        [ -s "$pidfile" ] && kill "$(cat "$pidfile")" 2>/dev/null || true
    done
    sleep 2
    if pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null; then
        die "a slurmctld or slurmd is already running on this machine; stop it first"
    fi
fi

# --- Working directory -------------------------------------------------------
rm -rf "$WORK"
mkdir -p "$WORK"/{etc,state,spool,log,run,bin,jobs,out}
chmod 755 "$WORK"
ln -s "$BIN" "$WORK/bin/railwear"
export PATH=$WORK/bin:$PATH
export SLURM_CONF=$WORK/etc/slurm.conf

STARTED=() # pid files of the daemons started, last started first
PASSED=0
cleanup() {
    set +e
    if [ ${#STARTED[@]} -gt 0 ] && [ -f "$SLURM_CONF" ]; then
        scancel --user="$(id -un)" 2>/dev/null
    fi
    for pidfile in "${STARTED[@]}"; do
        pid=$(cat "$pidfile" 2>/dev/null) || continue
        kill "$pid" 2>/dev/null
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
        kill -0 "$pid" 2>/dev/null && kill -KILL "$pid" 2>/dev/null
    done
    if [ "$PASSED" = 1 ]; then
        rm -rf "$WORK"
    else
        echo "slurm-local: kept $WORK (logs in $WORK/log, job output in $WORK/jobs)" >&2
    fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# --- munge -------------------------------------------------------------------
if [ ! -s /etc/munge/munge.key ]; then
    say "creating /etc/munge/munge.key"
    install -d -o munge -g munge -m 700 /etc/munge
    runuser -u munge -- mungekey --create --keyfile=/etc/munge/munge.key
fi
install -d -o munge -g munge -m 755 "$WORK/munge"
SOCKET=$WORK/munge/munge.socket
runuser -u munge -- munged --socket="$SOCKET" --pid-file="$WORK/munge/munged.pid" \
    --log-file="$WORK/munge/munged.log" --seed-file="$WORK/munge/munged.seed"
STARTED=("$WORK/munge/munged.pid" "${STARTED[@]}")
munge -n --socket="$SOCKET" | unmunge --socket="$SOCKET" >/dev/null \
    || die "munge does not work: $(tail -5 "$WORK/munge/munged.log")"

# --- slurm.conf --------------------------------------------------------------
HOST=$(hostname -s)
CPUS=$(nproc)
MEM_MB=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
REAL_MEM=$(( MEM_MB / 2 < 1024 ? MEM_MB / 2 : 1024 ))
cat >"$SLURM_CONF" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster for checking
# examples/slurm/, everything under $WORK.
ClusterName=railwear-local
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCKET
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool/slurmd-%n
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$WORK/etc/plugstack.conf
# No systemd, no cgroups needed (a container).
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
# Finished jobs stay visible to scontrol long enough to read their states.
MinJobAge=900
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$REAL_MEM State=UNKNOWN
PartitionName=debug Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
: >"$WORK/etc/plugstack.conf"
# Not used by the plugins above; here so no cgroup.conf elsewhere is looked for.
cat >"$WORK/etc/cgroup.conf" <<EOF
CgroupAutomount=no
ConstrainCores=no
ConstrainRAMSpace=no
EOF

# --- slurmctld, slurmd -------------------------------------------------------
slurmctld
STARTED=("$WORK/run/slurmctld.pid" "${STARTED[@]}")
slurmd
STARTED=("$WORK/run/slurmd.pid" "${STARTED[@]}")
for i in $(seq "$TIMEOUT"); do
    state=$(sinfo -h -N -n "$HOST" -o %t 2>/dev/null || true)
    [ "$state" = idle ] && break
    [ "$i" = "$TIMEOUT" ] && die "node $HOST not idle after $TIMEOUT s (sinfo: '${state}'); logs: $(tail -5 "$WORK"/log/*.log)"
    sleep 1
done
SLURM_VERSION=$(sinfo --version)
say "$SLURM_VERSION up: node $HOST idle, $CPUS CPUs, partition debug"

if [ -n "${RAILWEAR_SLURM_CPUS:-}" ]; then
    CPT=(--cpus-per-task="$RAILWEAR_SLURM_CPUS")
elif [ "$CPUS" -ge 4 ]; then
    CPT=() # the script's own --cpus-per-task=4
else
    CPT=(--cpus-per-task=1)
fi

# --- helpers -------------------------------------------------------------------
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", (b - a) / 1e9 }'; }
submit() { sbatch --parsable --chdir="$WORK/jobs" "$@" | cut -d';' -f1; }

# Waits until none of the jobs is pending, running or completing.
wait_jobs() {
    local ids=$1 i
    for i in $(seq "$TIMEOUT"); do
        [ -z "$(squeue -h -j "$ids" -o %i 2>/dev/null)" ] && return 0
        sleep 1
    done
    die "jobs $ids still queued after $TIMEOUT s: $(squeue -j "$ids")"
}

# The final states of a job's tasks, one per line: "<id> <state> <exit code>".
job_states() {
    scontrol -o show job "$1" | awk '{
        delete f
        for (k = 1; k <= NF; k++) { split($k, kv, "="); f[kv[1]] = kv[2] }
        id = ("ArrayTaskId" in f) ? f["ArrayJobId"] "_" f["ArrayTaskId"] : f["JobId"]
        print id, f["JobState"], f["ExitCode"]
    }'
}

# Fails unless every task of the jobs completed.
expect_completed() {
    local id bad=0
    for id in "$@"; do
        if job_states "$id" | grep -v ' COMPLETED 0:0$'; then bad=1; fi
    done
    if [ "$bad" = 1 ]; then
        tail -n 20 "$WORK"/jobs/*.out >&2 || true
        die "a job did not complete"
    fi
}

# Compares OUT's merged table (and summary) with a local run of the study.
compare() {
    local study=$1 out=$2 local_dir=$3 verdict=0
    railwear sweep --study "$study" --threads 1 --out "$local_dir" >/dev/null
    if cmp "$out/table.csv" "$local_dir/table.csv"; then
        say "cmp table.csv: identical ($(($(wc -l <"$out/table.csv") - 1)) cases, $(wc -c <"$out/table.csv") bytes)"
    else
        verdict=1
    fi
    if cmp "$out/summary.md" "$local_dir/summary.md"; then
        say "cmp summary.md: identical"
    else
        verdict=1
    fi
    return "$verdict"
}

RESULT=0

# --- 1. The array and the merge ------------------------------------------------
OUT=$WORK/out/array
t0=$(date +%s%N)
ARRAY=$(submit --array="1-$SHARDS%$THROTTLE" "${CPT[@]}" --output="$WORK/jobs/slurm-%A_%a.out" \
    "$ROOT/examples/slurm/sweep.sbatch" "$STUDY" "$OUT")
MERGE=$(submit --dependency="afterok:$ARRAY" --output="$WORK/jobs/merge-%j.out" \
    "$ROOT/examples/slurm/merge.sbatch" "$OUT")
say "submitted array job $ARRAY (--array=1-$SHARDS%$THROTTLE ${CPT[*]}) and merge job $MERGE (afterok:$ARRAY)"
# The array first: if a task fails, the merge waits for ever
# (DependencyNeverSatisfied).
wait_jobs "$ARRAY"
expect_completed "$ARRAY"
wait_jobs "$MERGE"
t1=$(date +%s%N)
expect_completed "$MERGE"
job_states "$ARRAY" | sed 's/^/slurm-local:   job /'
say "array + merge: $(elapsed "$t0" "$t1") s wall from submission to merged table"
if compare "$STUDY" "$OUT" "$WORK/out/local"; then
    say "PASS: $SHARDS-task job array + merge == local railwear sweep"
else
    say "FAIL: $SHARDS-task job array + merge != local railwear sweep"
    RESULT=1
fi

# --- 2. A task cancelled mid-run and resubmitted --------------------------------
if [ "$RESUBMIT" = 1 ]; then
    # The same study with an E7 budget ten times larger: each case takes
    # long enough to cancel a task between two of its records.
    SLOW=$WORK/jobs/$(basename "$STUDY" .toml)-slow.toml
    sed -E 's/^(e7_budget *= *)([0-9]+)/\1\20/' "$STUDY" >"$SLOW"
    grep -qE '^e7_budget *= *[0-9]+0$' "$SLOW" || die "$STUDY has no e7_budget line to slow it down"
    OUT=$WORK/out/resubmit
    VICTIM=$(( SHARDS > 1 ? 2 : 1 ))
    t0=$(date +%s%N)
    ARRAY=$(submit --array="1-$SHARDS%$THROTTLE" "${CPT[@]}" --output="$WORK/jobs/slurm-%A_%a.out" \
        "$ROOT/examples/slurm/sweep.sbatch" "$SLOW" "$OUT")
    records=$OUT/shard-$VICTIM/records-$VICTIM-of-$SHARDS.jsonl
    for i in $(seq $((TIMEOUT * 10))); do
        [ -s "$records" ] && [ "$(wc -l <"$records")" -ge 1 ] && break
        [ "$i" = $((TIMEOUT * 10)) ] && die "task $VICTIM recorded nothing in $TIMEOUT s"
        sleep 0.1
    done
    scancel "${ARRAY}_$VICTIM"
    wait_jobs "$ARRAY"
    victim_state=$(job_states "${ARRAY}_$VICTIM" | awk '{ print $2 }')
    recorded=$(grep -c '' "$records" || true)
    shard_cases=$(awk -v n="$SHARDS" -v i="$VICTIM" 'NR > 1 && (NR - 2) % n == i - 1' "$WORK/out/local/table.csv" | wc -l)
    say "resubmission: array job $ARRAY, task $VICTIM $victim_state after writing $recorded record line(s) for its $shard_cases cases"
    [ "$victim_state" = CANCELLED ] || die "task $VICTIM was not cancelled mid-run ($victim_state); nothing to resubmit"
    AGAIN=$(submit --array="$VICTIM" "${CPT[@]}" --output="$WORK/jobs/slurm-%A_%a.out" \
        "$ROOT/examples/slurm/sweep.sbatch" "$SLOW" "$OUT" "$SHARDS")
    MERGE=$(submit --dependency="afterok:$AGAIN" --output="$WORK/jobs/merge-%j.out" \
        "$ROOT/examples/slurm/merge.sbatch" "$OUT")
    say "resubmitted task $VICTIM as job $AGAIN (--array=$VICTIM, shard count $SHARDS), merge job $MERGE"
    wait_jobs "$AGAIN"
    expect_completed "$AGAIN"
    wait_jobs "$MERGE"
    t1=$(date +%s%N)
    expect_completed "$MERGE"
    grep -h 'already done' "$WORK/jobs/slurm-${AGAIN}_$VICTIM.out" | sed 's/^/slurm-local:   /' || true
    say "cancel + resubmit + merge: $(elapsed "$t0" "$t1") s wall"
    if compare "$SLOW" "$OUT" "$WORK/out/local-slow"; then
        say "PASS: array with task $VICTIM cancelled and resubmitted + merge == local railwear sweep"
    else
        say "FAIL: array with task $VICTIM cancelled and resubmitted + merge != local railwear sweep"
        RESULT=1
    fi
fi

if [ "$RESULT" = 0 ]; then
    PASSED=1
    say "PASS ($SLURM_VERSION, $SHARDS shards)"
else
    say "FAIL"
fi
exit "$RESULT"
