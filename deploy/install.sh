#!/usr/bin/env bash
# Installs a built GripFarm (deploy/build.sh first) on this machine, or into a root directory:
#   deploy/install.sh [--root DIR] [--prefix /usr/local] [--build BUILD_DIR]
# cmake's install script (binary, scenarios, systemd units, SLURM script, docs:
# deploy/install.cmake) into DIR/PREFIX, without writing into the build or source tree (cmake
# --install would leave install_manifest.txt in the build dir: the list of files goes to
# PREFIX/share/gripfarm/installed-files.txt instead, which deploy/uninstall.sh reads), then
# /etc/gripfarm (in DIR): worker-lab.env and coordinator-lab.env from the templates (never
# overwriting an existing one) and keys/ (root:gripfarm, 0750). With the real root (the default)
# it also creates the system user gripfarm the units run as, reloads systemd if it runs, and names
# runtime packages (deploy/runtime-packages.txt) that are missing.
# deploy/README.md walks through what comes next.
set -euo pipefail
SOURCE=$(cd "$(dirname "$0")/.." && pwd)
ROOT=/
PREFIX=/usr/local
BUILD=$SOURCE/build
usage() {
  echo "usage: deploy/install.sh [--root DIR] [--prefix /usr/local] [--build BUILD_DIR]" >&2
  exit 2
}
while (($# > 0)); do
  case $1 in
    --root) (($# >= 2)) || usage; ROOT=$2; shift 2 ;;
    --prefix) (($# >= 2)) || usage; PREFIX=$2; shift 2 ;;
    --build) (($# >= 2)) || usage; BUILD=$2; shift 2 ;;
    -h | --help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "deploy/install.sh: unknown argument $1" >&2; usage ;;
  esac
done
BUILD=$(cd "$BUILD" 2>/dev/null && pwd) || { echo "deploy/install.sh: --build: no such directory" >&2; exit 2; }
[[ $PREFIX == /* ]] || { echo "deploy/install.sh: --prefix $PREFIX: must be an absolute path" >&2; exit 2; }
if [[ ! -x $BUILD/cli/gripfarm ]]; then
  echo "deploy/install.sh: $BUILD/cli/gripfarm not found: build first (bash deploy/build.sh, or --build DIR)" >&2
  exit 2
fi
mkdir -p "$ROOT"
ROOT=$(cd "$ROOT" && pwd)
DEST=${ROOT%/}  # "" for the real root

# cmake --install "$BUILD", with its list of installed files written to a temporary directory:
# the build dir may be a user's (read-only to root on NFS) and is left as it is.
STAGE=$(mktemp -d "${TMPDIR:-/tmp}/gripfarm-install.XXXXXX")
trap 'rm -rf "$STAGE"' EXIT
manifest_line="file(WRITE \"$BUILD/\${CMAKE_INSTALL_MANIFEST}\""
grep -qF "$manifest_line" "$BUILD/cmake_install.cmake" || {
  echo "deploy/install.sh: $BUILD/cmake_install.cmake: no manifest line to redirect (another CMake?); use cmake --install $BUILD" >&2
  exit 2
}
while IFS= read -r line; do
  [[ $line == "$manifest_line" ]] && line="file(WRITE \"$STAGE/\${CMAKE_INSTALL_MANIFEST}\""
  printf '%s\n' "$line"
done <"$BUILD/cmake_install.cmake" >"$STAGE/cmake_install.cmake"
DESTDIR=$DEST cmake -DCMAKE_INSTALL_PREFIX="$PREFIX" -P "$STAGE/cmake_install.cmake" >/dev/null
# What deploy/uninstall.sh removes: cmake's list (DESTDIR stripped), the units (written by
# install.cmake's own code, which cmake does not list) and this list itself.
SHARE=$DEST$PREFIX/share/gripfarm
{
  sed "s|^$DEST||" "$STAGE/install_manifest.txt"
  echo
  printf '%s\n' "$PREFIX/lib/systemd/system/gripfarm-worker@.service" \
    "$PREFIX/lib/systemd/system/gripfarm-coordinator@.service" \
    "$PREFIX/share/gripfarm/uninstall.sh" "$PREFIX/share/gripfarm/installed-files.txt"
} | sed '/^$/d' | sort -u >"$STAGE/installed-files.txt"
install -m 0755 "$SOURCE/deploy/uninstall.sh" "$SHARE/uninstall.sh"
install -m 0644 "$STAGE/installed-files.txt" "$SHARE/installed-files.txt"

# /etc/gripfarm: env files from the templates, paths set to the prefix.
ETC=$DEST/etc/gripfarm
mkdir -p "$ETC"
for role in worker coordinator; do
  target=$ETC/$role-lab.env
  if [[ -e $target ]]; then
    echo "kept $target"
    continue
  fi
  sed "s|/usr/local/share/gripfarm|$PREFIX/share/gripfarm|g" \
    "$DEST$PREFIX/share/gripfarm/systemd/$role.env" >"$target"
  chmod 0644 "$target"
  echo "wrote $target"
done
mkdir -p "$ETC/keys"
chmod 0750 "$ETC/keys"

if [[ -z $DEST ]]; then
  if ! getent passwd gripfarm >/dev/null; then
    useradd --system --user-group --no-create-home --home-dir /var/lib/gripfarm \
      --shell /usr/sbin/nologin gripfarm
    echo "created the system user gripfarm"
  fi
  chgrp gripfarm "$ETC/keys"
  if [[ -d /run/systemd/system ]] && command -v systemctl >/dev/null; then systemctl daemon-reload; fi
  missing=()
  while read -r package; do
    [[ -z $package || $package == \#* ]] && continue
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
  done <"$SOURCE/deploy/runtime-packages.txt"
  if ((${#missing[@]} > 0)); then
    echo "missing runtime packages: apt-get install ${missing[*]}" >&2
  fi
fi
echo "installed $PREFIX/bin/gripfarm into ${DEST:-/}; units: $PREFIX/lib/systemd/system/gripfarm-{worker,coordinator}@.service; next: deploy/README.md; to remove: $PREFIX/share/gripfarm/uninstall.sh"
