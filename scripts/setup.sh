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
echo "== configuring (Release)"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
echo "== building"
cmake --build build -j "${ILOT_JOBS:-2}"
