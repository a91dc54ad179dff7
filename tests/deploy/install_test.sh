#!/usr/bin/env bash
# deploy/install.sh into a temporary root (--root, --prefix /opt/gripfarm): the files are where
# deploy/install.cmake says, nothing is written into the source or build tree (as root: also
# installing as an unprivileged user from a build it cannot write to), the installed binary runs
# and evaluates an installed scenario, the units name the installed binary, the installed SLURM
# script finds it, a second install keeps edited /etc files, bad arguments exit 2, and
# deploy/runtime-packages.txt holds the package of every library the binary needs. The
# uninstaller (default prefix /usr/local, an instance enabled with systemctl --root) leaves no
# file of GripFarm in the prefix and no unit or link; /etc/gripfarm stays until --purge.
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
touch "$T/before"
bash "$SOURCE/deploy/install.sh" --root "$R" --prefix "$P" --build "$BUILD" >"$T/install.log" 2>&1 ||
  fail "install.sh: $(cat "$T/install.log")"
# Other tests may write into the build dir meanwhile: only install's own files there are checked.
written=$(find "$SOURCE" -path "$BUILD" -prune -o -newer "$T/before" -print)
[[ -z $written ]] || fail "install.sh wrote into the source tree: $written"
[[ -e $BUILD/install_manifest.txt && $BUILD/install_manifest.txt -nt $T/before ]] &&
  fail "install.sh wrote $BUILD/install_manifest.txt"
ok "nothing written into the source or build tree"
for f in bin/gripfarm share/gripfarm/slurm/gripfarm.sbatch share/gripfarm/systemd/worker.env \
  share/gripfarm/systemd/coordinator.env lib/systemd/system/gripfarm-worker@.service \
  lib/systemd/system/gripfarm-coordinator@.service share/doc/gripfarm/README.md \
  share/doc/gripfarm/deploy/README.md share/doc/gripfarm/docs/farm.md \
  share/doc/gripfarm/runtime-packages.txt share/gripfarm/uninstall.sh \
  share/gripfarm/installed-files.txt share/gripfarm/systemd/lab-network.conf \
  share/gripfarm/nftables/gripfarm-coordinator.nft; do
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

# As an unprivileged user, from a build dir and source tree it cannot write to: any write there
# fails the install.
if [[ $(id -u) -eq 0 ]] && command -v setpriv >/dev/null && getent passwd nobody >/dev/null &&
  setpriv --reuid nobody --regid nogroup --clear-groups test -r "$BUILD/cmake_install.cmake" 2>/dev/null; then
  chmod 0711 "$T"
  mkdir "$T/user"
  chown nobody "$T/user"
  if setpriv --reuid nobody --regid nogroup --clear-groups test -w "$BUILD"; then
    echo "SKIPPED (part): nobody can write into $BUILD"
  else
    setpriv --reuid nobody --regid nogroup --clear-groups env TMPDIR="$T/user" \
      bash "$SOURCE/deploy/install.sh" --root "$T/user/root" --prefix "$P" --build "$BUILD" \
      >"$T/user.log" 2>&1 || fail "install.sh as nobody from a read-only build: $(cat "$T/user.log")"
    cmp -s "$R$P/bin/gripfarm" "$T/user/root$P/bin/gripfarm" || fail "nobody's install differs"
    ok "an unprivileged install from a build dir it cannot write to"
  fi
else
  echo "SKIPPED (part): not root, no setpriv or the build is not readable by nobody"
fi

# The uninstaller: every installed file listed, then none left.
while read -r f; do
  [[ -e $R$f ]] || fail "installed-files.txt lists $f, which is not installed"
done <"$R$P/share/gripfarm/installed-files.txt"
unlisted=$(cd "$R" && find ".$P" -type f | sed 's|^\.||' | sort | comm -23 - <(sort "$R$P/share/gripfarm/installed-files.txt"))
[[ -z $unlisted ]] || fail "installed but not in installed-files.txt: $unlisted"
U=$T/uroot
bash "$SOURCE/deploy/install.sh" --root "$U" --build "$BUILD" >"$T/u.log" 2>&1 || fail "install.sh into $U: $(cat "$T/u.log")"
if command -v systemctl >/dev/null && systemctl --root="$U" enable gripfarm-worker@lab.service >"$T/enable.log" 2>&1; then
  compgen -G "$U/etc/systemd/system/*.wants/gripfarm-worker@lab.service" >/dev/null || fail "systemctl --root enable made no link"
else
  echo "SKIPPED (part): systemctl --root enable: $(cat "$T/enable.log" 2>/dev/null)"
fi
mkdir -p "$U/etc/systemd/system/gripfarm-worker@lab.service.d" "$U/var/lib/gripfarm/runs"
echo "[Service]" >"$U/etc/systemd/system/gripfarm-worker@lab.service.d/override.conf"
"$U/usr/local/share/gripfarm/uninstall.sh" --root "$U" >"$T/uninstall.log" 2>&1 || fail "uninstall.sh: $(cat "$T/uninstall.log")"
left=$(find "$U/usr" "$U/etc" -name '*gripfarm*' ! -path "$U/etc/gripfarm*" ! -path '*/gripfarm-worker@lab.service.d*' -print
  find "$U/usr" -type f -print)
[[ -z $left ]] || fail "left after uninstall: $left"
[[ -s $U/etc/gripfarm/worker-lab.env && -d $U/etc/gripfarm/keys && -d $U/var/lib/gripfarm/runs ]] ||
  fail "uninstall removed /etc/gripfarm or /var/lib/gripfarm without --purge"
[[ -f $U/etc/systemd/system/gripfarm-worker@lab.service.d/override.conf ]] || fail "uninstall removed a drop-in without --purge"
status=0
bash "$SOURCE/deploy/uninstall.sh" --root "$U" >"$T/again.log" 2>&1 || status=$?
if [[ $status -ne 2 ]] || ! grep -q "installed-files.txt not found" "$T/again.log"; then
  fail "a second uninstall: exit $status, $(cat "$T/again.log")"
fi
bash "$SOURCE/deploy/install.sh" --root "$U" --build "$BUILD" >"$T/u.log" 2>&1 || fail "reinstall into $U"
bash "$SOURCE/deploy/uninstall.sh" --root "$U" --purge >"$T/purge.log" 2>&1 || fail "uninstall.sh --purge: $(cat "$T/purge.log")"
left=$(find "$U" -name '*gripfarm*' ! -path "$U/var/lib/gripfarm*" -print; find "$U/usr" -type f -print)
[[ -z $left ]] || fail "left after uninstall --purge: $left"
[[ -d $U/var/lib/gripfarm/runs ]] || fail "uninstall --purge removed /var/lib/gripfarm (the runs)"
ok "uninstall: no file, unit or link of GripFarm left; /etc/gripfarm kept until --purge, the runs always"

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
