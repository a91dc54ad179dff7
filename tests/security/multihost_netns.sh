#!/usr/bin/env bash
# A farm across "hosts" (docs/security.md): network namespaces on a bridge of their own, made and
# removed by this test (names unique per run, addresses 10.213.0.0/24 only inside them). The
# coordinator (CURVE, `--bind tcp://*:5555`) runs in one, keyed workers in two others; from a
# fourth, a worker with a key not in the allow-list and a keyless pyzmq script are refused and
# contribute nothing. One worker's link is cut mid-run and restored. The result equals a
# fault-free `gripfarm run` of the same scenario and seed, bit for bit, and every design has one
# final result in the journal. Exit 77 (skipped) without root, `ip` or network namespaces.
# usage: multihost_netns.sh GRIPFARM SCENARIO FORGING_WORKER_PY
set -euo pipefail
G=$1 SCENARIO=$2 FORGER=$3
PY=/usr/bin/python3
skip() { echo "SKIPPED: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root for ip netns"
command -v ip >/dev/null || skip "no ip command (iproute2)"
$PY -c 'import zmq' 2>/dev/null || skip "no python3-zmq for the keyless intruder"

tag="gfs$$"
hosts=(c a b x)  # coordinator, two keyed workers, the intruders
tmp=$(mktemp -d /tmp/gripfarm-netns-XXXXXX)
pids=()
cleanup() {
  exec 2>/dev/null  # no "Killed" job notices
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  for h in "${hosts[@]}" br; do ip netns del "$tag$h" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; echo "--- coordinator log"; cat "$tmp/c.log" 2>/dev/null || true; exit 1; }
# Polls a condition (no fixed sleeps): wait_until SECONDS WHAT COMMAND...
wait_until() {
  local limit=$1 what=$2; shift 2
  local end=$((SECONDS + limit))
  until "$@"; do
    ((SECONDS < end)) || fail "timed out after ${limit}s waiting for $what"
    sleep 0.05
  done
}
in_log() { grep -qF -- "$1" "$tmp/c.log"; }

ip netns add "${tag}br" 2>/dev/null || skip "cannot create network namespaces here"
ip -n "${tag}br" link add br0 type bridge 2>/dev/null || skip "no bridge support in this kernel"
ip -n "${tag}br" link set br0 up
i=1
for h in "${hosts[@]}"; do
  ip netns add "$tag$h"
  ip -n "$tag$h" link set lo up
  ip link add veth0 netns "$tag$h" type veth peer name "p$h" netns "${tag}br" 2>/dev/null ||
    skip "no veth support in this kernel"
  ip -n "$tag$h" addr add "10.213.0.$i/24" dev veth0
  ip -n "$tag$h" link set veth0 up
  ip -n "${tag}br" link set "p$h" master br0
  ip -n "${tag}br" link set "p$h" up
  i=$((i + 1))
done
run_in() { local h=$1; shift; ip netns exec "$tag$h" "$@"; }
# In the background: `ip netns exec` execs without forking, so $! is the command's own pid (the
# host:PID the coordinator logs).
spawn_in() { local h=$1; shift; exec ip netns exec "$tag$h" "$@"; }

for k in coord a b x; do "$G" keygen "$k" --out "$tmp" >/dev/null 2>&1; done
cat "$tmp/a.pub" "$tmp/b.pub" > "$tmp/workers.allow"
key_of() { sed -n 's/.*public-key = "\(.*\)"/\1/p' "$tmp/$1.pub"; }

# The fault-free reference, on this machine's loopback.
"$G" run --scenario "$SCENARIO" --workers 2 --slots 2 --run-dir "$tmp/ref" --quiet 2>"$tmp/ref.log" ||
  { cat "$tmp/ref.log"; fail "reference run"; }

# Without keys, binding every interface is refused.
if run_in c "$G" coordinator --scenario "$SCENARIO" --bind 'tcp://*:5555' --run-dir "$tmp/nokeys" \
  2>"$tmp/nokeys.log"; then fail "a keyless tcp://*:5555 bind was accepted"; fi
grep -q "gripfarm keygen" "$tmp/nokeys.log" || fail "the refusal does not say how to make keys"

endpoint=tcp://10.213.0.1:5555
spawn_in c "$G" coordinator --scenario "$SCENARIO" --bind 'tcp://*:5555' --run-dir "$tmp/run" \
  --key "$tmp/coord.key" --allow "$tmp/workers.allow" --heartbeat-ms 200 >"$tmp/c.log" 2>&1 &
coordinator=$!
pids+=("$coordinator")
wait_until 20 "the coordinator to listen" in_log "listening on"

# The intruders first: they must get nothing even with the coordinator idle and waiting.
spawn_in x "$G" worker --connect "$endpoint" --key "$tmp/x.key" --server-key "$tmp/coord.pub" \
  >"$tmp/x.log" 2>&1 &
intruder=$!
pids+=("$intruder")
spawn_in x "$PY" "$FORGER" --connect "$endpoint" --mode zero >"$tmp/forger.log" 2>&1 &
keyless=$!
pids+=("$keyless")
wait_until 20 "the unlisted key's refusal" in_log "refused a connection from 10.213.0.4 with key $(key_of x)"
wait_until 20 "the keyless client's failed handshake" in_log "failed the CURVE handshake"

for h in a b; do
  spawn_in "$h" "$G" worker --connect "$endpoint" --slots 2 --key "$tmp/$h.key" \
    --server-key "$tmp/coord.pub" >"$tmp/$h.log" 2>&1 &
  pids+=($!)
  eval "pid_$h=$!"
done
wait_until 30 "generation 3" in_log "gen 3/"
ip -n "${tag}br" link set pa down  # host a's cable pulled
wait_until 20 "host a to be declared dead" in_log ":$pid_a missed 3 heartbeats"
ip -n "${tag}br" link set pa up
joined_again() { (($(grep -cF ":$pid_a joined" "$tmp/c.log") >= 2)); }
wait_until 30 "host a to join again" joined_again

for _ in $(seq 1 1200); do kill -0 "$coordinator" 2>/dev/null || break; sleep 0.1; done
kill -0 "$coordinator" 2>/dev/null && fail "the coordinator did not finish within 120 s"
wait "$coordinator" || fail "coordinator exit status $?"

$PY - "$tmp" "$pid_a" "$pid_b" "$intruder" "$keyless" <<'PYEOF' || fail "checks"
import json, sys
tmp, a, b, intruder, keyless = sys.argv[1:]
got = json.load(open(f"{tmp}/run/result.json"))
want = json.load(open(f"{tmp}/ref/result.json"))
for key in ("best_genes", "best_fitness", "evaluations", "stop_reason"):
    assert got[key] == want[key], f"{key}: {got[key]!r} != fault-free {want[key]!r}"
genes, finals, workers = {}, {}, set()
for line in open(f"{tmp}/run/journal.jsonl"):
    j = json.loads(line)
    if j["type"] == "dispatch":
        workers.add(j["worker"].rsplit(":", 1)[1])
        for job in j.get("jobs", []):
            genes[job[0]] = job[1] if isinstance(job[1], str) else tuple(job[1])  # Z85 or numbers
    elif j["type"] == "result":
        # Format 5: runs [worker index, [entries]] naming "workers"; older: one "worker".
        runs = [(j["workers"][i], e) for i, e in j["results"]] if "workers" in j else \
            [(j["worker"], j["results"])]
        workers.update(w.rsplit(":", 1)[1] for w, _ in runs)
        for r in (r for _, entries in runs for r in entries):
            job_id, final = (r["job_id"], r.get("final", True)) if isinstance(r, dict) else \
                (r[0], not (len(r) > 4 and r[4] is False))
            if final:
                finals[genes[job_id]] = finals.get(genes[job_id], 0) + 1
    elif j["type"] == "implausible":
        raise AssertionError("an implausible result from an admitted worker: " + line)
twice = [g for g, n in finals.items() if n > 1]
assert not twice, f"designs with more than one final result: {twice[:3]}"
assert len(finals) == got["unique_designs"], (len(finals), got["unique_designs"])
assert {a, b} <= workers, f"both keyed hosts worked: {workers}"
assert not ({intruder, keyless} & workers), f"an intruder got work: {workers}"
print(f"PASS: best {got['best_fitness']!r} equals the fault-free run; {len(finals)} designs, "
      f"each with one final result; intruders refused")
PYEOF
grep -q ":$intruder joined\|:$keyless joined" "$tmp/c.log" && fail "an intruder joined"
exit 0
