#!/usr/bin/env bash
# deploy/slurm/gripfarm.sbatch across two SLURM nodes that are two network-namespace hosts: one
# slurmd each (`slurmd -N nodea`, `-N nodeb`, each in its own namespace, address and UTS name),
# slurmctld in a third, on a bridge of their own (names unique per run, 10.214.0.0/24 only inside
# them), all made for this test and removed at its end whatever happens (auth/none, no cgroups, no
# accounting; configuration, state and keys in a temporary directory). Checks:
#   1. GRIPFARM_KEYS=DIR with --verify-share 1 on --nodes=2: the script makes a key per node, both
#      nodes' workers join with their own key, every design is answered by both, the job ends
#      COMPLETED 0:0 and result.json equals a local `gripfarm run` of the same scenario and seed
#      (best genes, best fitness, evaluations, stop reason);
#   2. one key for both nodes (GRIPFARM_WORKER_ARGS=--key ...): the script warns, and the
#      coordinator logs that --verify-share waits for a worker with another key (no silent hang);
#      the test then cancels the job.
# Usage: slurm_two_nodes_test.sh GRIPFARM_BINARY SOURCE_DIR. Exit 77 (skipped) when not root,
# without SLURM (Debian 12: slurmctld slurmd slurm-client), `ip netns`, bridges or veth pairs.
set -euo pipefail
G=$(realpath "${1:?usage: slurm_two_nodes_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SOURCE_DIR=$(realpath "${2:?usage: slurm_two_nodes_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SCRIPT=$SOURCE_DIR/deploy/slurm/gripfarm.sbatch

skip() { echo "SKIPPED: $*"; exit 77; }
# shellcheck source=tests/deploy/netns_hosts.sh
source "$(dirname "$0")/netns_hosts.sh"
[[ $(id -u) -eq 0 ]] || skip "needs root (slurmd, ip netns)"
for tool in slurmctld slurmd sbatch scontrol squeue scancel sinfo; do
  command -v "$tool" >/dev/null || skip "$tool not installed (apt-get install slurmctld slurmd slurm-client)"
done
for plugin in auth_none cred_none proctrack_linuxproc; do
  compgen -G "/usr/lib/*/slurm-wlm/$plugin.so" >/dev/null || compgen -G "/usr/lib/slurm/$plugin.so" >/dev/null ||
    skip "SLURM plugin $plugin not found"
done
awk '$2 == "/sys/fs/cgroup" { found = 1 } END { exit !found }' /proc/mounts ||
  skip "no filesystem mounted on /sys/fs/cgroup, which slurmd needs"
command -v ip >/dev/null || skip "no ip command (iproute2)"
for tool in unshare nsenter; do command -v "$tool" >/dev/null || skip "no $tool (util-linux)"; done

tag="gfsl$$"
hosts=(nodea nodeb ctl)  # 10.214.0.1, .2, .3
declare -A ADDR=([nodea]=10.214.0.1 [nodeb]=10.214.0.2 [ctl]=10.214.0.3)
T=$(mktemp -d /tmp/gripfarm-slurm2-test.XXXXXX)
chmod 0755 "$T"
DAEMONS=()
cleanup() {
  local pid h
  exec 2>/dev/null  # no "Killed" job notices
  # Jobs still running (only after a failure) end first, then the daemons.
  ip netns exec "${tag}ctl" scancel --partition=test 2>/dev/null || true
  for ((i = 0; i < 50; ++i)); do
    [[ -z $(ip netns exec "${tag}ctl" squeue --noheader 2>/dev/null) ]] && break
    sleep 0.1
  done
  for pid in "${DAEMONS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in "${DAEMONS[@]}"; do
    for ((i = 0; i < 100; ++i)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  # Whatever the daemons left inside this test's namespaces (slurmstepd, workers).
  for h in "${hosts[@]}"; do
    for pid in $(ip netns pids "$tag$h" 2>/dev/null); do kill -KILL "$pid" 2>/dev/null || true; done
  done
  netns_remove "$tag" "${hosts[@]}"
  rm -rf "$T"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$T"/*.log "$T"/*.out; do [[ -f $f ]] && { echo "--- $f"; tail -n 40 "$f"; }; done
  exit 1
}
# Polls a condition (no fixed sleeps): wait_until SECONDS WHAT COMMAND...
wait_until() {
  local limit=$1 what=$2
  shift 2
  local end=$((SECONDS + limit))
  until "$@"; do
    ((SECONDS < end)) || fail "timed out after ${limit}s waiting for $what"
    sleep 0.1
  done
}

netns_hosts "$tag" 10.214.0 "${hosts[@]}"
# A host: its network namespace and its own host name (a worker's identity is host:pid and its
# key). nsenter, not `ip netns exec`: that mounts a fresh /sys, without the cgroup filesystem
# slurmd needs.
on() {
  local h=$1
  shift
  # shellcheck disable=SC2016  # expanded by the inner sh
  nsenter --net="/run/netns/$tag$h" unshare --uts sh -c 'hostname "$0"; exec "$@"' "$h" "$@"
}
ctl() { ip netns exec "${tag}ctl" "$@"; }

mkdir -p "$T/state" "$T/runs" "$T/spool-nodea" "$T/spool-nodeb"
# Each namespace has its own ports: the standard ones serve.
cat >"$T/slurm.conf" <<EOF
ClusterName=gftest2
SlurmctldHost=ctl(${ADDR[ctl]})
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool-%n
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd-%n.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd-%n.log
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
NodeName=nodea NodeAddr=${ADDR[nodea]} CPUs=1 State=UNKNOWN
NodeName=nodeb NodeAddr=${ADDR[nodeb]} CPUs=1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$T/slurm.conf
on ctl slurmctld -D -i -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 &
DAEMONS+=($!)
for node in nodea nodeb; do
  on "$node" slurmd -D -N "$node" -f "$SLURM_CONF" >"$T/slurmd-$node.out" 2>&1 &
  DAEMONS+=($!)
done
both_idle() { [[ $(ctl sinfo --noheader --Node --format=%T 2>/dev/null | sort -u) == idle ]] &&
  (($(ctl sinfo --noheader --Node --format=%N 2>/dev/null | wc -l) == 2)); }
wait_until 60 "both nodes idle" both_idle
echo "ok: slurmctld and two slurmd (nodea ${ADDR[nodea]}, nodeb ${ADDR[nodeb]}) up"

# A small gripper run: enough designs for both nodes to answer many, a few seconds of work.
SCENARIO=$SOURCE_DIR/scenarios/cylinder.json
SETS=(--set ga.population_size=8 --set ga.generations=4)
SEED=3
"$G" run --scenario "$SCENARIO" --workers 2 --run-dir "$T/runs/local" --seed "$SEED" "${SETS[@]}" \
  --quiet 2>"$T/local.log" || fail "the local reference run: $(cat "$T/local.log")"

# Submits the script from $T in the controller's namespace and prints the job id.
submit() {
  local out=$1
  shift
  (cd "$T" && ctl sbatch --parsable --nodes=2 --output="$T/$out" "$SCRIPT" "$@")
}
job_state() { ctl scontrol show job --oneliner "$1" | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
ended() { case $(job_state "$1") in PENDING | RUNNING | CONFIGURING | COMPLETING) return 1 ;; esac; }

# 1. A key per node from GRIPFARM_KEYS, every design verified on the other node.
export GRIPFARM=$G GRIPFARM_KEYS=$T/keys
JOB=$(submit keys.out "$SCENARIO" runs/keys --seed "$SEED" "${SETS[@]}" --verify-share 1)
wait_until 240 "job $JOB to end" ended "$JOB"
end=$(ctl scontrol show job --oneliner "$JOB" | grep -o 'JobState=[A-Z_]* .* ExitCode=[0-9:]*' |
  sed 's/ .* / /')
[[ $end == "JobState=COMPLETED ExitCode=0:0" ]] || fail "job $JOB ended $end"
if grep -E "Killed|forcing job termination|CANCELLED|error" "$T/keys.out"; then
  fail "job $JOB's output has the lines above"
fi
for name in coordinator nodea nodeb; do
  [[ $(stat -c %a "$T/keys/$name.key") == 600 ]] || fail "$name.key not made with mode 0600"
done
[[ $(stat -c %a "$T/keys") == 700 ]] || fail "the key directory is not 0700"
python3 - "$T" <<'EOF' || fail "the two-node run"
import json, sys
t = sys.argv[1]
got = json.load(open(f"{t}/runs/keys/result.json"))
want = json.load(open(f"{t}/runs/local/result.json"))
for key in ("best_genes", "best_fitness", "evaluations", "stop_reason"):
    assert got[key] == want[key], f"{key}: {got[key]!r} != the local run's {want[key]!r}"
def public(name):
    for line in open(f"{t}/keys/{name}.pub"):
        if "public-key" in line:
            return line.split('"')[1]
keys = {public("nodea"): "nodea", public("nodeb"): "nodeb"}
assert len(keys) == 2, "the nodes have the same key"
joined = {}
for line in open(f"{t}/runs/keys/workers.jsonl"):
    j = json.loads(line)
    if j["event"] == "join":
        joined[j["host"]] = j["key_id"]
assert joined == {"nodea": public("nodea"), "nodeb": public("nodeb")}, f"joins: {joined}"
answered = set()
for line in open(f"{t}/runs/keys/journal.jsonl"):
    j = json.loads(line)
    if j["type"] == "result":  # format 5 names its workers in "workers", older ones "worker"
        answered.update(w.rsplit(":", 1)[0] for w in j.get("workers", [j.get("worker")]))
    assert j["type"] != "implausible", line
assert answered == {"nodea", "nodeb"}, f"results journaled for {answered}"
print(f"ok: two nodes, a key each, --verify-share 1: best {got['best_fitness']!r} and "
      f"{got['evaluations']} evaluations equal the local run's")
EOF

# 2. One key on both nodes: the coordinator says why it waits.
unset GRIPFARM_KEYS
"$G" keygen shared --out "$T/keys" >/dev/null
cat "$T/keys/shared.pub" >"$T/keys/shared.allow"
export GRIPFARM_COORDINATOR_ARGS="--key $T/keys/coordinator.key --allow $T/keys/shared.allow"
export GRIPFARM_WORKER_ARGS="--key $T/keys/shared.key --server-key $T/keys/coordinator.pub"
JOB=$(submit shared.out "$SCENARIO" runs/shared --seed "$SEED" "${SETS[@]}" --verify-share 1)
says_why() { grep -q -- "--verify-share: job [0-9]* waits for a worker other than" "$T/shared.out"; }
wait_until 120 "the coordinator to say why --verify-share waits" says_why
grep -q "GRIPFARM_WORKER_ARGS gives every node the same --key" "$T/shared.out" ||
  fail "the script did not warn about one key on two nodes"
ended "$JOB" && fail "job $JOB ended although no design could be verified"
ctl scancel "$JOB"
wait_until 60 "job $JOB to end after scancel" ended "$JOB"
echo "ok: one key on two nodes: the script warns, the coordinator logs why it waits"
