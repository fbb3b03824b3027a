#!/usr/bin/env bash
# Runs the README's Slurm recipe on a real, single-node Slurm and checks the merged summary.json
# and samples.csv equal an unsharded run byte for byte. As root: installs Debian's slurm-wlm and
# munge when missing, builds the release `study` (cargo; CARGO_TARGET_DIR is honoured), starts a
# private munged, slurmctld and slurmd (own key, socket, ports, state and logs in a temp folder,
# SLURM_CONF pointing at it), submits scripts/slurm-shards.sbatch as a job array and the afterok
# merge job, waits for them (bounded), and stops the daemons it started, by pid, on exit. Writes
# nothing outside its temp folder (removed on success, kept on failure) except apt and cargo.
# Also checks that the README shows scripts/slurm-shards.sbatch verbatim.
# Environment: SLURM_CHECK_SHARDS [4], SLURM_CHECK_SAMPLES [5003], SLURM_CHECK_TIMEOUT [600] s.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
sbatch_file=scripts/slurm-shards.sbatch
shards=${SLURM_CHECK_SHARDS:-4}
samples=${SLURM_CHECK_SAMPLES:-5003}
timeout=${SLURM_CHECK_TIMEOUT:-600}
study_file=$repo/studies/launch-robustness.toml

say() { echo "slurm-check: $*"; }
die() { echo "slurm-check: error: $*" >&2; exit 1; }

# The first fenced block after the README line linking to the file must be the file itself.
readme_block() {
    awk -v name="($sbatch_file)" '
        !found && index($0, name) { found = 1; next }
        found == 1 && /^```/ { found = 2; next }
        found == 2 && /^```$/ { exit }
        found == 2 { print }' README.md
}
if ! diff -u <(readme_block) "$sbatch_file" >&2; then
    die "README.md does not show $sbatch_file verbatim (diff above: - README, + file)"
fi
say "README.md shows $sbatch_file verbatim"

[ "$(id -u)" = 0 ] || die "run as root (it starts slurmctld, slurmd and munged as root)"

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
    || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurm-wlm and munge"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

cargo build --release -p study --quiet
target=$(cargo metadata --format-version 1 --no-deps | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')
[ -x "$target/release/study" ] || die "no $target/release/study after cargo build"
export PATH="$target/release:$PATH"

begin=$SECONDS
tmp=$(mktemp -d "${TMPDIR:-/tmp}/slurm-check.XXXXXX")
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/logs" "$tmp/jobs"
chmod 700 "$tmp/munge"
munged_pid='' ctld_pid='' slurmd_pid='' jobid='' mergeid=''

stop() { # pid name: TERM, up to 10 s, then KILL
    local pid=$1 i
    [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null || return 0
    kill -TERM "$pid" 2>/dev/null || true
    for ((i = 0; i < 100; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
        say "$2 (pid $pid) ignored SIGTERM: SIGKILL"
        kill -KILL "$pid" 2>/dev/null || true
    fi
    wait "$pid" 2>/dev/null || true
}
cleanup() {
    local rc=$? i
    set +e
    if [ -n "$ctld_pid" ] && kill -0 "$ctld_pid" 2>/dev/null; then
        # Jobs still pending or running (a failure or a timeout): cancel them before the daemons go.
        local ids
        ids=$(squeue -h -o %A 2>/dev/null | tr '\n' ' ')
        if [ -n "${ids// /}" ]; then
            say "cancelling jobs left in the queue: $ids"
            scancel $ids
            for ((i = 0; i < 30; i++)); do
                [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
                sleep 1
            done
        fi
    fi
    stop "$slurmd_pid" slurmd
    stop "$ctld_pid" slurmctld
    stop "$munged_pid" munged
    if [ "$rc" = 0 ]; then
        rm -rf "$tmp"
    else
        say "FAILED (exit $rc); the cluster's configuration, logs and job outputs are in $tmp"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

logs() { # the daemons' logs and the jobs' outputs, for a failure message
    local f
    for f in "$tmp"/logs/* "$tmp"/jobs/*; do
        [ -s "$f" ] || continue
        # A daemon's stderr repeats its log file once that is open.
        case "$f" in *.out) [ -s "${f%.out}.log" ] && continue ;; esac
        echo "----- ${f#"$tmp"/} (last 40 lines)" >&2
        tail -n 40 "$f" >&2
    done
}
fail() { logs; die "$*"; }

# A free TCP port on 127.0.0.1 (nothing accepts a connection on it), not one in $*.
free_port() {
    local p
    while :; do
        p=$((20000 + RANDOM % 40000))
        case " $* " in *" $p "*) continue ;; esac
        (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return; }
    done
}
ctld_port=$(free_port)
slurmd_port=$(free_port "$ctld_port")
node=$(hostname -s)
mem_mb=$(awk '/^MemTotal:/ { m = int($2 / 1024 / 2); print (m > 0 ? m : 1) }' /proc/meminfo)
if [ -e /sys/fs/cgroup/cgroup.controllers ]; then cgroup=cgroup/v2; else cgroup=cgroup/v1; fi

export SLURM_CONF=$tmp/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=check
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/logs/slurmctld.log
SlurmdLogFile=$tmp/logs/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmdParameters=config_overrides
DependencyParameters=kill_invalid_depend
ReturnToService=2
MinJobAge=3600
KillWait=5
NodeName=$node NodeAddr=127.0.0.1 CPUs=2 RealMemory=$mem_mb State=UNKNOWN
PartitionName=check Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
cat >"$tmp/cgroup.conf" <<EOF
CgroupPlugin=$cgroup
IgnoreSystemd=yes
EOF

say "starting munged, slurmctld and slurmd (ports $ctld_port, $slurmd_port) in $tmp"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --foreground --force --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
    --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/logs/munged.log" \
    --seed-file="$tmp/munge/munged.seed" >"$tmp/logs/munged.out" 2>&1 &
munged_pid=$!
for ((i = 0; i < 100; i++)); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$tmp/munge/munge.socket" ] || fail "munged did not create its socket in 10 s"
slurmctld -D -c -f "$SLURM_CONF" >"$tmp/logs/slurmctld.out" 2>&1 &
ctld_pid=$!
slurmd -D -N "$node" -f "$SLURM_CONF" >"$tmp/logs/slurmd.out" 2>&1 &
slurmd_pid=$!

alive() {
    kill -0 "$munged_pid" 2>/dev/null || fail "munged exited"
    kill -0 "$ctld_pid" 2>/dev/null || fail "slurmctld exited"
    kill -0 "$slurmd_pid" 2>/dev/null || fail "slurmd exited"
}

# Bounded wait for the node to be idle.
state=''
for ((i = 0; i < 60; i++)); do
    alive
    state=$(scontrol -o show node "$node" 2>/dev/null | grep -o 'State=[A-Z_+]*' || true)
    case "$state" in State=IDLE*) break ;; esac
    sleep 1
done
case "$state" in State=IDLE*) ;; *) fail "node $node not idle after 60 s (${state:-no answer from slurmctld})" ;; esac
say "$(sinfo --version), node $node idle after $((SECONDS - begin)) s"

# The recipe: the job array, then the merge once every task completed.
cd "$tmp"
jobid=$(sbatch --parsable --array=0-$((shards - 1)) --output="$tmp/jobs/shard-%A_%a.out" \
    "$repo/$sbatch_file" "$study_file" "$samples" shards)
jobid=${jobid%%;*}
mergeid=$(sbatch --parsable --dependency=afterok:$jobid --output="$tmp/jobs/merge-%j.out" \
    --wrap 'study merge shards/* --out merged')
mergeid=${mergeid%%;*}
say "submitted job array $jobid ($shards shards of $samples samples) and merge job $mergeid"

# Bounded wait until the array's tasks and the merge job are all in a final state.
final='COMPLETED|FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|PREEMPTED|BOOT_FAIL|DEADLINE'
records() { scontrol -o show job "$1" 2>/dev/null || true; }
start=$SECONDS
while :; do
    alive
    all=$(records "$jobid"; records "$mergeid")
    if [ -n "$all" ] && ! grep -o 'JobState=[A-Z_]*' <<<"$all" | grep -qvE "^JobState=($final)$"; then
        break
    fi
    if grep -q "JobId=$mergeid .*Reason=DependencyNeverSatisfied" <<<"$all"; then
        echo "$all" >&2
        fail "the merge job's dependency can never be satisfied (a shard failed)"
    fi
    if ((SECONDS - start > timeout)); then
        echo "$all" >&2
        fail "the jobs did not finish within $timeout s"
    fi
    sleep 1
done
say "jobs finished after $((SECONDS - start)) s"

# Every task 0..N-1 and the merge: COMPLETED with exit code 0.
ok=' JobState=COMPLETED .* ExitCode=0:0( |$)'
tasks=$(records "$jobid")
for ((k = 0; k < shards; k++)); do
    line=$(grep -E "ArrayTaskId=$k( |$)" <<<"$tasks" || true)
    [ -n "$line" ] || { echo "$tasks" >&2; fail "no record of task $k of job array $jobid"; }
    grep -qE "$ok" <<<"$line" \
        || { echo "$line" >&2; fail "task $k of job array $jobid did not complete with exit code 0"; }
done
n=$(grep -c 'ArrayTaskId=' <<<"$tasks")
[ "$n" = "$shards" ] || { echo "$tasks" >&2; fail "job array $jobid has $n tasks, not $shards"; }
merge=$(records "$mergeid")
grep -qE "$ok" <<<"$merge" \
    || { echo "$merge" >&2; fail "merge job $mergeid did not complete with exit code 0"; }
say "all $shards tasks of job array $jobid and merge job $mergeid completed with exit code 0"

# The same study unsharded, outside Slurm; the merged outputs must be identical.
study run "$study_file" --samples "$samples" --out "$tmp/unsharded" --quiet >"$tmp/logs/unsharded.out" 2>&1 \
    || fail "the unsharded run failed (exit $?)"
for f in summary.json samples.csv; do
    cmp "$tmp/merged/$f" "$tmp/unsharded/$f" || fail "merged $f differs from the unsharded run's"
    say "merged $f = unsharded $f ($(wc -c <"$tmp/unsharded/$f") bytes, cmp)"
done
say "ok: $shards Slurm shards of $samples samples merged into exactly the unsharded outputs" \
    "($((SECONDS - begin)) s after the build)"
