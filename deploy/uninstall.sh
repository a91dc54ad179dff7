#!/usr/bin/env bash
# Removes what deploy/install.sh installed, from this machine or a root directory:
#   PREFIX/share/gripfarm/uninstall.sh [--root DIR] [--purge]
#   deploy/uninstall.sh [--root DIR] [--prefix /usr/local] [--purge]
# Stops and disables every gripfarm-worker@ / gripfarm-coordinator@ instance (when systemd runs),
# removes their enablement links, every file of PREFIX/share/gripfarm/installed-files.txt and
# GripFarm's own directories (share/gripfarm, share/doc/gripfarm), and reloads systemd.
# Kept: /etc/gripfarm (env files and keys), drop-ins (systemctl edit), the user gripfarm and
# /var/lib/gripfarm (the run dirs: results). --purge removes /etc/gripfarm, the drop-ins and the
# user too; /var/lib/gripfarm is never removed (copy the runs you want, then rm -r it).
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=/
PREFIX=
PURGE=0
usage() {
  echo "usage: uninstall.sh [--root DIR] [--prefix /usr/local] [--purge]" >&2
  exit 2
}
while (($# > 0)); do
  case $1 in
    --root) (($# >= 2)) || usage; ROOT=$2; shift 2 ;;
    --prefix) (($# >= 2)) || usage; PREFIX=$2; shift 2 ;;
    --purge) PURGE=1; shift ;;
    -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "uninstall.sh: unknown argument $1" >&2; usage ;;
  esac
done
ROOT=$(cd "$ROOT" 2>/dev/null && pwd) || { echo "uninstall.sh: --root: no such directory" >&2; exit 2; }
DEST=${ROOT%/}  # "" for the real root
if [[ -z $PREFIX ]]; then
  # The installed copy (PREFIX/share/gripfarm/uninstall.sh) knows its prefix; the source tree's
  # copy defaults to install.sh's.
  if [[ -f $HERE/installed-files.txt && $HERE == */share/gripfarm ]]; then
    PREFIX=${HERE%/share/gripfarm}
    PREFIX=${PREFIX#"$DEST"}
  else
    PREFIX=/usr/local
  fi
fi
[[ $PREFIX == /* ]] || { echo "uninstall.sh: --prefix $PREFIX: must be an absolute path" >&2; exit 2; }
PREFIX=${PREFIX%/}
LIST=$DEST$PREFIX/share/gripfarm/installed-files.txt
if [[ ! -f $LIST ]]; then
  echo "uninstall.sh: $LIST not found: nothing installed by deploy/install.sh under ${DEST:-}$PREFIX (or give --prefix)" >&2
  exit 2
fi
UNITS=$DEST/etc/systemd/system

# 1. The instances: stopped and disabled while their units still exist.
if [[ -z $DEST && -d /run/systemd/system ]] && command -v systemctl >/dev/null; then
  mapfile -t running < <(systemctl list-units --all --plain --no-legend 'gripfarm-worker@*' \
    'gripfarm-coordinator@*' | awk '{ print $1 }')
  if ((${#running[@]} > 0)); then systemctl disable --now "${running[@]}" || true; fi
fi
# Enablement links (systemctl enable), also of instances never started or in a --root.
if [[ -d $UNITS ]]; then
  find "$UNITS" -path '*.wants/*' \( -name 'gripfarm-worker@*.service' -o \
    -name 'gripfarm-coordinator@*.service' \) -type l -print -delete | sed 's/^/removed /'
fi

# 2. The files, only ones under the prefix (the list is data, not trusted to point elsewhere).
removed=0
while IFS= read -r file; do
  [[ $file == "$PREFIX"/* && $file != *..* ]] || { echo "uninstall.sh: skipped $file (outside $PREFIX)" >&2; continue; }
  if [[ -e $DEST$file || -L $DEST$file ]]; then rm -f -- "$DEST$file"; removed=$((removed + 1)); fi
done <"$LIST"
for dir in share/gripfarm share/doc/gripfarm; do
  if [[ -d $DEST$PREFIX/$dir ]]; then
    find "$DEST$PREFIX/$dir" -depth -type d -empty -delete
    [[ ! -e $DEST$PREFIX/$dir ]] || echo "uninstall.sh: kept $PREFIX/$dir: it holds files GripFarm did not install" >&2
  fi
done
echo "removed $removed files under ${DEST}$PREFIX"

# 3. Configuration and the user: only with --purge.
if ((PURGE)); then
  rm -rf -- "$DEST/etc/gripfarm"
  if [[ -d $UNITS ]]; then
    find "$UNITS" -maxdepth 1 -type d \( -name 'gripfarm-worker@*.service.d' -o \
      -name 'gripfarm-coordinator@*.service.d' \) -exec rm -rf -- {} +
  fi
  echo "removed /etc/gripfarm (env files, keys) and the units' drop-ins"
  if [[ -z $DEST ]] && getent passwd gripfarm >/dev/null; then
    userdel gripfarm
    echo "removed the user gripfarm"
  fi
else
  echo "kept /etc/gripfarm (env files, keys), drop-ins and the user gripfarm (--purge removes them)"
fi
[[ -d $DEST/var/lib/gripfarm ]] && echo "kept /var/lib/gripfarm (the run dirs): remove it yourself once the runs are copied"
if [[ -z $DEST && -d /run/systemd/system ]] && command -v systemctl >/dev/null; then systemctl daemon-reload; fi
exit 0
