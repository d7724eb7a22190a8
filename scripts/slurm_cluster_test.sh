#!/usr/bin/env bash
# A real one-node Slurm cluster on this machine, and a small benchmark grid through
# `ctsdg-sim bench --executor slurm`:
#  0. skips, with one loud line on stderr ("Slurm cluster test skipped: <why>; run as
#     root or install slurm") and exit 0, when it cannot run: not root, or Slurm not
#     installed. With CTSDG_REQUIRE_SLURM=1 (set by .ci/run and `make test-slurm`) it
#     never skips: not root is a failure, and missing packages are installed;
#  1. installs Debian's slurmctld, slurmd, slurm-client and munge with apt-get if they
#     are missing and CTSDG_REQUIRE_SLURM=1 (fails loudly when that is impossible);
#  2. writes a munge key (dd from /dev/urandom, owner munge, mode 400) and a generated
#     slurm.conf (SlurmUser=root, proctrack/linuxproc, task/none, select/cons_tres,
#     state/spool/pid/log under a temporary directory, non-default ports, NodeName =
#     the short hostname with CPUs from nproc), starts munged, slurmctld and slurmd;
#  3. runs a tiny suite (3 roundabout domains, erm, leave-one-out, closed loop: 3
#     training + 3 closed-loop jobs) with the local executor and with
#     --executor slurm (prepare job -> training array -> closed-loop array), and checks
#     that the collected tables are byte-identical; then that a rerun submits nothing,
#     that `bench status` counts every job done, that Ctrl-C on a watching submission
#     leaves its jobs queued, that a second submission is refused meanwhile, and that
#     `bench cancel` removes them;
#  4. stops every daemon it started, by pid, whatever happened.
# Runs as root only. Stops by itself: the whole run is under `timeout` (TEST_TIMEOUT_S,
# default 480 s). Usage: scripts/slurm_cluster_test.sh [path/to/ctsdg-sim]
set -euo pipefail

if [[ "${SLURM_TEST_INNER:-}" != 1 ]]; then
    export SLURM_TEST_INNER=1
    exec timeout --signal=TERM --kill-after=20 "${TEST_TIMEOUT_S:-480}" "$0" "$@"
fi

ROOT=$(cd "$(dirname "$0")/.." && pwd)
fail() { echo "slurm test: FAILED: $*" >&2; exit 1; }
# 0. Skip (exit 0, one loud line) when this machine cannot run the test, unless
# CTSDG_REQUIRE_SLURM=1 asks for the real test (then the reason is a failure).
skip() {
    [[ "${CTSDG_REQUIRE_SLURM:-}" == 1 ]] && fail "$* (CTSDG_REQUIRE_SLURM=1: the cluster test may not be skipped)"
    echo "Slurm cluster test skipped: $*; run as root or install slurm" >&2
    exit 0
}
[[ $(id -u) == 0 ]] || skip "not running as root (uid $(id -u); slurmd runs the jobs as root here)"
need=()
for exe in slurmctld slurmd sbatch squeue scancel munged; do
    command -v "$exe" >/dev/null 2>&1 || need+=("$exe")
done
((${#need[@]} == 0)) || [[ "${CTSDG_REQUIRE_SLURM:-}" == 1 ]] || skip "Slurm is not installed (no ${need[*]} on PATH)"
BIN=$(realpath "${1:-$ROOT/target/release/ctsdg-sim}")
[[ -x "$BIN" ]] || fail "no binary at $BIN (run cargo build --release first)"

# 1. Packages (only with CTSDG_REQUIRE_SLURM=1, see 0).
if ((${#need[@]})); then
    command -v apt-get >/dev/null 2>&1 || fail "Slurm is not installed (no ${need[*]} on PATH) and there is no apt-get to install it"
    echo "slurm test: missing ${need[*]}: installing slurmctld slurmd slurm-client munge with apt-get" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >&2 || fail "apt-get update failed: no package mirror reachable, so Slurm cannot be installed"
    apt-get install -y -q slurmctld slurmd slurm-client munge >&2 || fail "apt-get install slurmctld slurmd slurm-client munge failed"
    for exe in slurmctld slurmd sbatch squeue scancel munged; do
        command -v "$exe" >/dev/null 2>&1 || fail "$exe still missing after apt-get install"
    done
fi
id munge >/dev/null 2>&1 || fail "no munge user (the munge package creates it)"

# 2. The cluster, under a temporary directory.
T=$(mktemp -d /tmp/ctsdg-slurm.XXXXXX)
chmod 755 "$T"
PIDS=()
cleanup() {
    local rc=$?
    set +e
    for pidfile in "$T/slurmd.pid" "$T/slurmctld.pid" "$T/munge-run/munged.pid"; do
        [[ -s "$pidfile" ]] || continue
        pid=$(cat "$pidfile")
        kill "$pid" 2>/dev/null
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -0 "$pid" 2>/dev/null && kill -9 "$pid" 2>/dev/null
    done
    # Job processes slurmd started are its children: gone with it, but say if not.
    if pgrep -f "$T" >/dev/null 2>&1; then
        echo "slurm test: processes still using $T:" >&2
        pgrep -af "$T" >&2
    fi
    if ((rc != 0)); then
        echo "slurm test: logs in $T/log (kept)" >&2
        tail -n 20 "$T"/log/*.log >&2 2>/dev/null
    else
        rm -rf "$T"
    fi
    exit $rc
}
trap cleanup EXIT
trap 'echo "slurm test: timed out or interrupted" >&2; exit 1' TERM INT

mkdir -p "$T/munge" "$T/munge-run" "$T/state" "$T/spool" "$T/log"
# The key's directory is private; the socket's must be reachable by every user.
chown munge:munge "$T/munge" "$T/munge-run"
chmod 700 "$T/munge"
chmod 755 "$T/munge-run"
dd if=/dev/urandom of="$T/munge/munge.key" bs=1 count=1024 status=none
chown munge:munge "$T/munge/munge.key"
chmod 400 "$T/munge/munge.key"
SOCKET="$T/munge-run/munge.socket"
runuser -u munge -- munged --key-file="$T/munge/munge.key" --socket="$SOCKET" \
    --pid-file="$T/munge-run/munged.pid" --log-file="$T/munge/munged.log" --seed-file="$T/munge/munged.seed" \
    || fail "munged did not start: $(cat "$T/munge/munged.log" 2>/dev/null)"
for _ in $(seq 50); do [[ -S "$SOCKET" ]] && break; sleep 0.1; done
[[ -S "$SOCKET" ]] || fail "munged made no socket"

HOST=$(hostname -s)
CPUS=$(nproc)
# Non-default ports (6817/6818 are Slurm's), chosen per run so that two runs do not meet.
PORT=$((20000 + RANDOM % 20000))
cat > "$T/slurm.conf" <<EOF
# Generated by scripts/slurm_cluster_test.sh
ClusterName=ctsdgtest
SlurmctldHost=$HOST
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
AuthInfo=socket=$SOCKET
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
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
NodeName=$HOST CPUs=$CPUS State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$T/slurm.conf"
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start"
for _ in $(seq 100); do
    state=$(sinfo -h -N -o %t 2>/dev/null | head -n1 || true)
    [[ "$state" == idle* ]] && break
    sleep 0.2
done
[[ "${state:-}" == idle* ]] || fail "node $HOST is not idle (state '${state:-none}')"
echo "slurm test: cluster up (node $HOST, $CPUS CPUs, ports $PORT/$((PORT + 1))) in $T" >&2

# 3. The same tiny grid, local and on Slurm.
cat > "$T/tiny.toml" <<'EOF'
[suite]
name = "tiny"
seed = 5
EOF
for spec in "A 45 80 yield" "B 90 80 stop" "C 120 40 stop"; do
    read -r name angle length rule <<<"$spec"
    cat >> "$T/tiny.toml" <<EOF

[[domain]]
name = "$name"
speed_limit = "25 mph"
rule = "$rule"
duration_s = 600
paths = { intersect_angle_deg = $angle, length_m = $length }
topology = { kind = "roundabout", radius_m = 22, legs_deg = [0, 90, 180, 270], approach_length_m = 80 }
demand = { veh_per_hour = 400 }
[domain.drivers]
types = 4
sigma = { uniform = [0.3, 0.6] }
tau = { uniform = [1.0, 1.6] }
jmTimegapMinor = { uniform = [0.4, 1.6] }
EOF
done
cat >> "$T/tiny.toml" <<'EOF'

[extraction.tiny]
samples_per_class = 12
time_limit_s = 3000

[benchmark]
seeds = 1
methods = ["erm"]
preset = "tiny"
[[benchmark.split]]
leave_one_out = ["A", "B", "C"]
[benchmark.training.tiny]
max_epochs = 4
patience = 2
[benchmark.closed_loop]
methods = ["erm"]
duration_s = 300
react = true
EOF

cd "$T"
"$BIN" bench tiny.toml --out local --data data-local --nets nets-local --jobs "$CPUS" > local.out 2>&1 || { cat local.out >&2; fail "local run failed"; }
"$BIN" bench tiny.toml --out slurm --data data-slurm --nets nets-slurm --executor slurm --cpus-per-task 1 --time 10:00 --max-parallel "$CPUS" \
    > slurm.out 2>&1 || { cat slurm.out >&2; for f in slurm/slurm/logs/*; do echo "== $f" >&2; tail -n 20 "$f" >&2; done; fail "slurm run failed"; }
cat slurm.out >&2
grep -q "submitted prepare (Slurm job" slurm.out || fail "no prepare job was submitted (stale datasets must be built in a Slurm job)"
grep -q "submitted train (Slurm job .*array of 3 task" slurm.out || fail "no training array of 3 tasks"
grep -q "submitted closed-loop (Slurm job .*array of 3 task" slurm.out || fail "no closed-loop array of 3 tasks"
grep -q -- "--dependency=afterok" slurm/slurm/train.sbatch && fail "dependencies belong on the sbatch command line, not in the script"
[[ -f slurm/slurm/prepare.sbatch && -f slurm/slurm/train.sbatch && -f slurm/slurm/closed-loop.sbatch ]] || fail "generated scripts missing in slurm/slurm/"
# The datasets were built by the prepare job, on the cluster, as locally.
for d in A B C; do
    cmp -s "data-local/$d/windows.csv" "data-slurm/$d/windows.csv" || fail "dataset $d differs between local and Slurm"
done
# The collected tables, byte for byte.
ls local/tables/* >/dev/null 2>&1 || fail "the local run wrote no tables"
diff -r local/tables slurm/tables >&2 || fail "the tables differ between the local and the Slurm executor"
n_local=$(wc -l < local/results.jsonl)
n_slurm=$(wc -l < slurm/results.jsonl)
[[ "$n_local" == 6 && "$n_slurm" == 6 ]] || fail "results.jsonl lines: local $n_local, slurm $n_slurm (want 6 each)"
# Resume: everything is done, nothing is submitted, the tables stay.
"$BIN" bench tiny.toml --out slurm --data data-slurm --nets nets-slurm --executor slurm > rerun.out 2>&1 || { cat rerun.out >&2; fail "rerun failed"; }
grep -q "6 jobs, all done: nothing to submit" rerun.out || { cat rerun.out >&2; fail "the rerun submitted work"; }
diff -r local/tables slurm/tables >&2 || fail "the tables changed on the rerun"
"$BIN" bench status slurm > status.out 2>&1 || { cat status.out >&2; fail "bench status failed"; }
grep -q "6 jobs: 6 done, 0 running, 0 pending, 0 failed, 0 not done" status.out || { cat status.out >&2; fail "bench status does not count 6 done jobs"; }
grep -q "^squeue: none of these jobs is queued or running" status.out || { cat status.out >&2; fail "bench status did not ask squeue"; }
# Ctrl-C and cancel: a new grid (datasets current: no prepare job) held in the queue,
# watched, interrupted (the jobs must stay queued), then cancelled.
"$BIN" bench tiny.toml --out held --data data-slurm --nets nets-slurm --executor slurm --sbatch-arg=--hold > held.out 2>&1 &
watcher=$!
for _ in $(seq 150); do grep -q "^submitted closed-loop" held.out && break; sleep 0.2; done
sleep 1
kill -INT "$watcher"
rc=0
wait "$watcher" || rc=$?
[[ $rc == 130 ]] || { cat held.out >&2; fail "Ctrl-C while watching: exit $rc, not 130"; }
grep -q "stopped watching; the submitted Slurm jobs .* keep running" held.out || { cat held.out >&2; fail "Ctrl-C did not say that the jobs keep running"; }
grep -q "submitted prepare" held.out && fail "a prepare job although the datasets are current"
grep -q "submitted train (Slurm job .*array of 3 task" held.out || { cat held.out >&2; fail "held submission: no training array"; }
[[ -n "$(squeue -h -o %i)" ]] || fail "the jobs left the queue on Ctrl-C"
"$BIN" bench status held > held-status.out 2>&1
grep -q "6 jobs: 0 done, 0 running, 6 pending" held-status.out || { cat held-status.out >&2; fail "bench status does not show 6 pending jobs"; }
"$BIN" bench tiny.toml --out held --data data-slurm --nets nets-slurm --executor slurm --no-wait > again.out 2>&1 && fail "a second submission while the first is queued was accepted"
grep -q "still queued or running" again.out || { cat again.out >&2; fail "no clear refusal of a second submission"; }
"$BIN" bench cancel held > cancel.out 2>&1 || { cat cancel.out >&2; fail "bench cancel failed"; }
for _ in $(seq 50); do
    [[ -z "$(squeue -h -o %i)" ]] && break
    sleep 0.2
done
[[ -z "$(squeue -h -o %i)" ]] || fail "jobs still queued after bench cancel: $(squeue -h)"
echo "slurm test: ok (tables identical to the local executor's; resume, status, Ctrl-C and cancel work)" >&2
