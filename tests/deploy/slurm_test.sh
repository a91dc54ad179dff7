#!/usr/bin/env bash
# deploy/slurm/gripfarm.sbatch on a real SLURM: a single-node cluster (slurmctld + slurmd, as root,
# configuration and state in a temporary directory, auth/none, no cgroups, no accounting) made
# for this test and stopped at its end, whatever happens. Checks:
#   1. a job ends COMPLETED with exit code 0, without "Killed" / "forcing job termination" /
#      "CANCELLED" in its output, with result.json (of the seed given after the run dir), the
#      binary found next to the script when GRIPFARM is not set;
#   2. two jobs at once on the node: no port clash, neither's worker joins the other's coordinator;
#   3. re-submitting a finished run dir: "already finished", every file byte-identical.
# Usage: slurm_test.sh GRIPFARM_BINARY SOURCE_DIR. Exit 77 (skipped) when not root or SLURM is
# not installed (Debian 12: slurmctld slurmd slurm-client; deploy/setup.sh installs them).
set -euo pipefail
GRIPFARM_BIN=$(realpath "${1:?usage: slurm_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SOURCE_DIR=$(realpath "${2:?usage: slurm_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SCRIPT=$SOURCE_DIR/deploy/slurm/gripfarm.sbatch

skip() { echo "SKIPPED: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root (slurmd runs jobs as any user)"
for tool in slurmctld slurmd sbatch scontrol squeue scancel sinfo; do
  command -v "$tool" >/dev/null || skip "$tool not installed (apt-get install slurmctld slurmd slurm-client)"
done
for plugin in auth_none cred_none proctrack_linuxproc; do
  compgen -G "/usr/lib/*/slurm-wlm/$plugin.so" >/dev/null || compgen -G "/usr/lib/slurm/$plugin.so" >/dev/null ||
    skip "SLURM plugin $plugin not found"
done
# slurmd 22.05 will not start without a filesystem on /sys/fs/cgroup (whatever its plugins), as
# in a chroot or container that mounts none.
awk '$2 == "/sys/fs/cgroup" { found = 1 } END { exit !found }' /proc/mounts ||
  skip "no filesystem mounted on /sys/fs/cgroup, which slurmd needs"

T=$(mktemp -d /tmp/gripfarm-slurm-test.XXXXXX)
CTLD=
SLURMD=
stop_daemons() {
  local pid
  if [[ -n $CTLD ]]; then  # jobs still running (only after a failure) end first
    scancel --partition=test 2>/dev/null || true
    for ((i = 0; i < 100; ++i)); do
      [[ -z $(squeue --noheader 2>/dev/null) ]] && break
      sleep 0.1
    done
  fi
  for pid in $SLURMD $CTLD; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in $SLURMD $CTLD; do
    for ((i = 0; i < 100; ++i)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  rm -rf "$T"
}
trap stop_daemons EXIT
fail() {
  echo "FAIL: $*"
  for f in "$T"/*.log "$T"/*.out; do [[ -f $f ]] && { echo "--- $f"; tail -n 40 "$f"; }; done
  exit 1
}

free_port() {
  python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])' 2>/dev/null ||
    echo $((20000 + RANDOM % 20000))
}
CPUS=$(nproc)
((CPUS >= 2)) || skip "needs 2 CPUs for two jobs at once"
mkdir -p "$T/state" "$T/spool" "$T/runs"
cat >"$T/slurm.conf" <<EOF
ClusterName=gftest
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SwitchType=switch/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 &
CTLD=$!
slurmd -D -N localhost -f "$SLURM_CONF" >"$T/slurmd.out" 2>&1 &
SLURMD=$!
for ((i = 0; i < 300; ++i)); do
  [[ $(sinfo --noheader --format=%T 2>/dev/null) == idle ]] && break
  kill -0 "$CTLD" 2>/dev/null && kill -0 "$SLURMD" 2>/dev/null || fail "a SLURM daemon ended"
  sleep 0.1
done
[[ $(sinfo --noheader --format=%T 2>/dev/null) == idle ]] || fail "the node did not become idle in 30 s"

# An analytic scenario whose evaluations sleep (mean 30 ms): a job lasts about 7 s on one slot,
# long enough for two jobs to overlap even when slurmctld starts the second one a few seconds
# after the first (with 10 ms, about 2.5 s a job, a loaded machine saw them run one after the
# other).
cat >"$T/s.json" <<'EOF'
{"name": "slurm-test", "objective": "synthetic", "dimension": 4, "seed": 11, "timeout_s": 5,
 "synthetic": {"function": "sphere", "mean_sleep_s": 0.03, "distribution": "exponential"},
 "ga": {"population_size": 12, "generations": 20, "fitness_limit": -1, "stall_generations": 1000}}
EOF

# Submits the script (from $T: relative paths as a user would) and prints the job id.
submit() {
  local out=$1
  shift
  (cd "$T" && sbatch --parsable --output="$T/$out" "$SCRIPT" "$@")
}
# Waits until the job left PENDING/RUNNING (deadline 120 s); prints "STATE EXITCODE".
wait_job() {
  local info state
  for ((i = 0; i < 1200; ++i)); do
    info=$(scontrol show job --oneliner "$1")
    state=$(grep -o 'JobState=[A-Z_]*' <<<"$info" | cut -d= -f2)
    case $state in PENDING | RUNNING | CONFIGURING | COMPLETING) sleep 0.1 ;; *) break ;; esac
  done
  echo "$state $(grep -o ' ExitCode=[0-9:]*' <<<"$info" | cut -d= -f2)"
}
check_clean_end() {  # job id, output file
  local end
  end=$(wait_job "$1")
  [[ $end == "COMPLETED 0:0" ]] || fail "job $1 ended $end"
  if grep -E "Killed|forcing job termination|CANCELLED|error" "$T/$2"; then
    fail "job $1's output ($2) has the lines above"
  fi
}

# 1. One job, the binary found next to the script (a source tree's build/) or given by GRIPFARM.
if [[ $GRIPFARM_BIN == "$SOURCE_DIR/build/cli/gripfarm" ]]; then unset GRIPFARM; else export GRIPFARM=$GRIPFARM_BIN; fi
JOB=$(submit one.out s.json runs/one --seed 5)
check_clean_end "$JOB" one.out
[[ -s $T/runs/one/result.json ]] || fail "no result.json"
grep -q '"seed": 5,' "$T/runs/one/result.json" || fail "--seed 5 did not reach the run"
grep -q "joined with 1 slot(s)" "$T/one.out" || fail "the worker did not join with the job's one CPU"
echo "ok: one job COMPLETED, exit 0, no Killed noise, result.json with seed 5"
export GRIPFARM=$GRIPFARM_BIN

# 2. Two jobs at once on the same node, one CPU each.
JOB_A=$(submit a.out s.json runs/a)
JOB_B=$(submit b.out s.json runs/b --set ga.population_size=14)
check_clean_end "$JOB_A" a.out
check_clean_end "$JOB_B" b.out
for run in a b; do
  [[ -s $T/runs/$run/result.json ]] || fail "job $run: no result.json"
  [[ $(grep -c "joined with" "$T/$run.out") -eq 1 ]] || fail "job $run: not exactly one worker joined"
  grep -q "1 worker(s)" "$T/$run.out" || fail "job $run: its worker did not join"
done
workers_of() { grep -o '"worker":"[^"]*"' "$T/runs/$1/journal.jsonl" | sort -u; }
[[ -n $(workers_of a) && -z $(comm -12 <(workers_of a) <(workers_of b)) ]] ||
  fail "a worker served both jobs: $(comm -12 <(workers_of a) <(workers_of b))"
# They really ran at the same time: each journal's first line time is before the other's last.
first_t() { head -n 1 "$T/runs/$1/journal.jsonl" | grep -o '"t":[0-9.]*' | cut -d: -f2; }
last_t() { grep -o '"t":[0-9.]*' "$T/runs/$1/journal.jsonl" | tail -n 1 | cut -d: -f2; }
python3 - "$(first_t a)" "$(last_t a)" "$(first_t b)" "$(last_t b)" <<'EOF' || fail "the two jobs did not overlap"
import sys
a0, a1, b0, b1 = map(float, sys.argv[1:])
sys.exit(0 if a0 < b1 and b0 < a1 else 1)
EOF
echo "ok: two jobs at once, each with its own port and worker"

# 3. Re-submitting the finished run dir leaves it as it is.
before=$(cd "$T/runs/one" && sha256sum -- *)
JOB=$(submit again.out s.json runs/one --seed 5)
check_clean_end "$JOB" again.out
grep -q "already finished" "$T/again.out" || fail "the resubmission did not say 'already finished'"
grep -q "joined with" "$T/again.out" && fail "a worker was started for a finished run"
[[ $(cd "$T/runs/one" && sha256sum -- *) == "$before" ]] || fail "the finished run dir changed"
echo "ok: resubmitting the finished run dir: already finished, every file unchanged"
