#!/usr/bin/env bash
# deploy/install.sh into a temporary root (--root, --prefix /opt/gripfarm): the files are where
# deploy/install.cmake says, the installed binary runs and evaluates an installed scenario, the
# units name the installed binary, the installed SLURM script finds it, a second install keeps
# edited /etc files, bad arguments exit 2, and deploy/runtime-packages.txt holds the package of
# every library the binary needs.
# Usage: install_test.sh GRIPFARM_BINARY SOURCE_DIR (the binary's build dir is installed).
set -euo pipefail
BIN=$(realpath "${1:?usage: install_test.sh GRIPFARM_BINARY SOURCE_DIR}")
SOURCE=$(realpath "${2:?usage: install_test.sh GRIPFARM_BINARY SOURCE_DIR}")
BUILD=$(dirname "$(dirname "$BIN")")
command -v cmake >/dev/null || { echo "SKIPPED: cmake not found"; exit 77; }
T=$(mktemp -d /tmp/gripfarm-install-test.XXXXXX)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
ok() { echo "ok: $*"; }

P=/opt/gripfarm
R=$T/root
bash "$SOURCE/deploy/install.sh" --root "$R" --prefix "$P" --build "$BUILD" >"$T/install.log" 2>&1 ||
  fail "install.sh: $(cat "$T/install.log")"
for f in bin/gripfarm share/gripfarm/slurm/gripfarm.sbatch share/gripfarm/systemd/worker.env \
  share/gripfarm/systemd/coordinator.env lib/systemd/system/gripfarm-worker@.service \
  lib/systemd/system/gripfarm-coordinator@.service share/doc/gripfarm/README.md \
  share/doc/gripfarm/deploy/README.md share/doc/gripfarm/docs/farm.md \
  share/doc/gripfarm/runtime-packages.txt; do
  [[ -s $R$P/$f ]] || fail "$P/$f not installed"
done
for f in "$SOURCE"/scenarios/*.json; do
  cmp -s "$f" "$R$P/share/gripfarm/scenarios/$(basename "$f")" || fail "scenario $(basename "$f") not installed"
done
[[ -x $R$P/bin/gripfarm && -x $R$P/share/gripfarm/slurm/gripfarm.sbatch ]] || fail "not executable"
for f in worker-lab.env coordinator-lab.env; do [[ -s $R/etc/gripfarm/$f ]] || fail "/etc/gripfarm/$f missing"; done
[[ -d $R/etc/gripfarm/keys && $(stat -c %a "$R/etc/gripfarm/keys") == 750 ]] || fail "/etc/gripfarm/keys not 0750"
ok "files installed under $P and /etc/gripfarm"

"$R$P/bin/gripfarm" --help >"$T/help.txt" || fail "installed gripfarm --help"
grep -q "coordinator" "$T/help.txt" || fail "--help does not list the subcommands"
scenario=$(sed -n 's/^GRIPFARM_SCENARIO=//p' "$R/etc/gripfarm/coordinator-lab.env")
[[ $scenario == "$P/share/gripfarm/scenarios/cylinder.json" ]] || fail "coordinator-lab.env names $scenario"
"$R$P/bin/gripfarm" eval --scenario "$R$scenario" >"$T/eval.json" || fail "installed gripfarm eval on $scenario"
grep -q '"status"' "$T/eval.json" || fail "eval printed no result"
ok "the installed binary runs and evaluates the installed scenario"

for unit in "$R$P"/lib/systemd/system/*.service; do
  grep -q "/usr/local" "$unit" && fail "$(basename "$unit") still names /usr/local"
  grep -q "$P/bin/gripfarm worker\|exec $P/bin/gripfarm coordinator" "$unit" || fail "$(basename "$unit") does not run $P/bin/gripfarm"
done
script_dir=$R$P/share/gripfarm/slurm
[[ $(realpath "$script_dir/../../../bin/gripfarm") == "$R$P/bin/gripfarm" ]] || fail "the SLURM script's ../../../bin/gripfarm is not the binary"
# shellcheck disable=SC2016  # the script's own text
grep -q '"$dir/../../../bin/gripfarm"' "$script_dir/gripfarm.sbatch" || fail "the SLURM script does not look in ../../../bin"
ok "the units and the SLURM script name the installed binary"

echo "# edited" >>"$R/etc/gripfarm/worker-lab.env"
bash "$SOURCE/deploy/install.sh" --root "$R" --prefix "$P" --build "$BUILD" >"$T/again.log" 2>&1 || fail "second install"
grep -q "# edited" "$R/etc/gripfarm/worker-lab.env" || fail "a second install overwrote worker-lab.env"
ok "a second install keeps /etc/gripfarm"

for bad in "--prefix relative/dir" "--frobnicate" "--build $T/nowhere"; do
  status=0
  # shellcheck disable=SC2086
  bash "$SOURCE/deploy/install.sh" --root "$T/bad" $bad >"$T/bad.log" 2>&1 || status=$?
  if [[ $status -ne 2 ]] || ! grep -q "deploy/install.sh" "$T/bad.log"; then
    fail "install.sh $bad: exit $status, $(cat "$T/bad.log")"
  fi
done
ok "bad arguments: exit 2 with a message"

if command -v dpkg >/dev/null && command -v readelf >/dev/null; then
  while read -r lib; do
    path=$(ldd "$BIN" | awk -v l="$lib" '$1 == l { print $3 }')
    package=$(dpkg -S "$(realpath "$path")" 2>/dev/null | head -n 1 | cut -d: -f1 || true)
    [[ -n $package ]] || package=$(dpkg -S "$path" 2>/dev/null | head -n 1 | cut -d: -f1 || true)
    grep -qx "$package" "$SOURCE/deploy/runtime-packages.txt" || fail "$lib ($package) is not in deploy/runtime-packages.txt"
  done < <(readelf -d "$BIN" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p')
  ok "deploy/runtime-packages.txt holds the package of every library the binary needs"
else
  echo "SKIPPED (part): dpkg or readelf missing, runtime-packages.txt not checked"
fi
