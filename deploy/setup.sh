#!/usr/bin/env bash
# Installs GripFarm's build and run dependencies from Debian 12 packages (needs root).
# Idempotent: when every package is already installed it does nothing, not even apt-get update.
set -euo pipefail
packages=(
  build-essential cmake pkg-config git
  libode-dev libeigen3-dev libzmq3-dev cppzmq-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev libpagmo-dev
  python3-zmq iproute2  # iproute2: the network-namespace tests (tests/security, tests/deploy)
  nftables  # tests/deploy/firewall_test.sh loads deploy/nftables/ in a network namespace
  # tests/deploy: a real single-node SLURM, systemd-analyze for the units, strace for their
  # system call filter
  slurmctld slurmd slurm-client systemd strace
  chromium  # the report tests render report.html headless (tests/report/chromium_test.cpp)
)
packages+=("$@")  # more packages: deploy/test-sanitizers.sh and deploy/fuzz.sh add clang's
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  exit 0
fi
if [[ $(id -u) -ne 0 ]]; then
  SUDO=sudo
else
  SUDO=
fi
echo "gripfarm setup: installing ${missing[*]}" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
