#!/usr/bin/env bash
# deploy/nftables/gripfarm-coordinator.nft as deploy/README.md ("Firewall") says to use it: its
# lab set edited to one address, loaded with `nft -f` (twice: it replaces its own table) in the
# coordinator's network namespace, on a bridge of this test's own (names unique per run,
# 10.215.0.0/24 only inside them). A worker at the lab address joins and the run finishes; a
# worker at another address, started first, never joins and its connections hit the reject rule.
# Exit 77 (skipped) without root, nft, `ip netns`, bridges or veth pairs.
# Usage: firewall_test.sh GRIPFARM_BINARY SOURCE_DIR
set -euo pipefail
G=$(realpath "${1:?usage: firewall_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SOURCE_DIR=$(realpath "${2:?usage: firewall_test.sh GRIPFARM_BINARY SOURCE_DIR}")
RULES=$SOURCE_DIR/deploy/nftables/gripfarm-coordinator.nft
skip() { echo "SKIPPED: $*"; exit 77; }
# shellcheck source=tests/deploy/netns_hosts.sh
source "$(dirname "$0")/netns_hosts.sh"
[[ $(id -u) -eq 0 ]] || skip "needs root for ip netns and nft"
command -v ip >/dev/null || skip "no ip command (iproute2)"
command -v nft >/dev/null || skip "no nft (apt-get install nftables)"

tag="gffw$$"
hosts=(c lab x)  # 10.215.0.1, .2, .3
T=$(mktemp -d /tmp/gripfarm-firewall-test.XXXXXX)
pids=()
cleanup() {
  exec 2>/dev/null
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  netns_remove "$tag" "${hosts[@]}"
  rm -rf "$T"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$T"/*.log; do [[ -f $f ]] && { echo "--- $f"; tail -n 20 "$f"; }; done; exit 1; }

netns_hosts "$tag" 10.215.0 "${hosts[@]}"
# `ip netns exec` execs without forking: $! is the command's own pid.
spawn_in() { local h=$1; shift; exec ip netns exec "$tag$h" "$@"; }

# The admin's edit: the lab is one address.
sed 's|elements = { 192.168.17.0/24 }|elements = { 10.215.0.2 }|' "$RULES" >"$T/rules.nft"
grep -q "10.215.0.2" "$T/rules.nft" || fail "the lab_ipv4 set line of $RULES changed: update this test"
ip netns exec "${tag}c" nft -f "$T/rules.nft" || fail "nft -f: the rules do not load"
ip netns exec "${tag}c" nft -f "$T/rules.nft" || fail "nft -f a second time: the rules do not reload"
[[ $(ip netns exec "${tag}c" nft list ruleset | grep -c "reject with tcp reset") -eq 1 ]] ||
  fail "loading twice did not replace the table"
rejected() {
  ip netns exec "${tag}c" nft list chain inet gripfarm input | sed -n 's/.*counter packets \([0-9]*\).*reject.*/\1/p'
}

cat >"$T/s.json" <<'EOF'
{"name": "firewall-test", "objective": "synthetic", "dimension": 4, "seed": 5, "timeout_s": 5,
 "synthetic": {"function": "sphere"},
 "ga": {"population_size": 10, "generations": 10, "fitness_limit": -1, "stall_generations": 1000}}
EOF
spawn_in c "$G" coordinator --scenario "$T/s.json" --bind 'tcp://*:5555' --insecure \
  --run-dir "$T/run" --heartbeat-ms 200 >"$T/c.log" 2>&1 &
coordinator=$!
pids+=("$coordinator")
for ((i = 0; i < 200; ++i)); do grep -q "listening on" "$T/c.log" && break; sleep 0.05; done
grep -q "listening on" "$T/c.log" || fail "the coordinator did not listen"

# The outsider first, so that the coordinator idles while it knocks.
spawn_in x "$G" worker --connect tcp://10.215.0.1:5555 >"$T/x.log" 2>&1 &
pids+=($!)
for ((i = 0; i < 200; ++i)); do (($(rejected) > 0)) && break; sleep 0.05; done
(($(rejected) > 0)) || fail "the outsider's connection did not hit the reject rule"
spawn_in lab "$G" worker --connect tcp://10.215.0.1:5555 >"$T/lab.log" 2>&1 &
pids+=($!)
for ((i = 0; i < 1200; ++i)); do kill -0 "$coordinator" 2>/dev/null || break; sleep 0.05; done
kill -0 "$coordinator" 2>/dev/null && fail "the run did not finish within 60 s"
wait "$coordinator" || fail "coordinator exit status $?"
[[ -s $T/run/result.json ]] || fail "no result.json"
[[ $(grep -c '"event":"join"' "$T/run/workers.jsonl") -eq 1 ]] || fail "not exactly one worker joined"
grep -q '"address":"10.215.0.2"' "$T/run/workers.jsonl" || fail "the lab's worker did not join"
grep -q '10.215.0.3' "$T/run/workers.jsonl" && fail "the outsider reached the coordinator"
echo "ok: the lab's address joins, another is reset ($(rejected) packets) and never joins"
