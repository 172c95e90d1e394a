#!/usr/bin/env bash
# Installs every Debian package ilot needs (scripts/packages.txt) and builds it in Release
# into build/ (all executables in build/bin/). Idempotent: a second run only rebuilds.
set -euo pipefail
cd "$(dirname "$0")/.."
pkgs=$(grep -v -E '^\s*(#|$)' scripts/packages.txt | tr '\n' ' ')
missing=$(dpkg-query -W -f='${Package} ${Status}\n' $pkgs 2>/dev/null | grep -v 'install ok installed' | cut -d' ' -f1 || true)
# dpkg-query prints nothing for never-seen packages; compare the lists.
installed=$(dpkg-query -W -f='${Package}\n' $pkgs 2>/dev/null | sort -u || true)
for p in $pkgs; do grep -qx "$p" <<<"$installed" || missing="$missing $p"; done
if [ -n "$(echo $missing)" ]; then
  echo "== installing Debian packages:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends $missing
fi
# Containers (deploy/, CTest label container): podman runs here with runc and no default ulimits
# (../shared/notes/containers.md). An existing /etc/containers/containers.conf is kept; the tests
# use deploy/containers/containers.conf through CONTAINERS_CONF either way. ILOT_CONTAINERS=0: skip.
if [ "${ILOT_CONTAINERS:-1}" != 0 ] && command -v podman >/dev/null &&
  [ ! -e /etc/containers/containers.conf ]; then
  echo "== podman: /etc/containers/containers.conf (runc, no default ulimits)"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO install -D -m 0644 deploy/containers/containers.conf /etc/containers/containers.conf
fi
echo "== configuring (Release)"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
echo "== building"
cmake --build build -j "${ILOT_JOBS:-2}"
