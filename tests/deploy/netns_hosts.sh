# shellcheck shell=bash
# Sourced by tests/deploy's network-namespace tests: "hosts" on a bridge of their own, as
# tests/security/multihost_netns.sh makes them. The caller defines skip() (exit 77).
# netns_hosts TAG SUBNET HOST...: namespace TAGbr holds the bridge; namespace TAGHOST, for the i-th
# HOST (from 1), has lo and veth0 at SUBNET.i/24. Skips where namespaces, bridges or veth pairs
# cannot be made.
netns_hosts() {
  local tag=$1 subnet=$2 i=1 h
  shift 2
  ip netns add "${tag}br" 2>/dev/null || skip "cannot create network namespaces here"
  ip -n "${tag}br" link add br0 type bridge 2>/dev/null || skip "no bridge support in this kernel"
  ip -n "${tag}br" link set br0 up
  for h in "$@"; do
    ip netns add "$tag$h"
    ip -n "$tag$h" link set lo up
    ip link add veth0 netns "$tag$h" type veth peer name "p$h" netns "${tag}br" 2>/dev/null ||
      skip "no veth support in this kernel"
    ip -n "$tag$h" addr add "$subnet.$i/24" dev veth0
    ip -n "$tag$h" link set veth0 up
    ip -n "${tag}br" link set "p$h" master br0
    ip -n "${tag}br" link set "p$h" up
    i=$((i + 1))
  done
}

# netns_remove TAG HOST...: the namespaces netns_hosts made (those that exist).
netns_remove() {
  local tag=$1 h
  shift
  for h in "$@" br; do ip netns del "$tag$h" 2>/dev/null || true; done
}
