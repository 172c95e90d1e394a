#!/usr/bin/env bash
# Lays out ilot's files of the runtime image under DEST, the same way for the Containerfile's
# build stage and for build-local.sh:
#   DEST/usr/local/bin/<binaries.txt>        stripped executables from BIN_DIR
#   DEST/usr/local/bin/ilot-healthcheck      gRPC health check of the container's service
#   DEST/opt/ilot/{robots,scenarios,scenes}  data files (the scenarios' ../robots paths hold)
#   DEST/usr/share/ilot/build-info           source commit and the binaries present
#   stage.sh BIN_DIR SRC_DIR DEST
# A missing required binary fails; a missing `planned` one is skipped with a message.
set -euo pipefail
bin=${1:?usage: stage.sh BIN_DIR SRC_DIR DEST}
src=${2:?usage: stage.sh BIN_DIR SRC_DIR DEST}
dest=${3:?usage: stage.sh BIN_DIR SRC_DIR DEST}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$dest/usr/local/bin" "$dest/opt/ilot" "$dest/usr/share/ilot"
present=()
while read -r name kind; do
  case "$name" in '' | '#'*) continue ;; esac
  if [ ! -x "$bin/$name" ]; then
    if [ "$kind" = planned ]; then
      echo "stage: skipping $name: $bin/$name is not built (planned: its service has not landed)"
      continue
    fi
    echo "stage: $bin/$name is missing (build it first: cmake --build build --target $name)" >&2
    exit 1
  fi
  if command -v strip >/dev/null; then
    strip --strip-unneeded -o "$dest/usr/local/bin/$name" "$bin/$name"
  else
    cp "$bin/$name" "$dest/usr/local/bin/$name"
  fi
  chmod 0755 "$dest/usr/local/bin/$name"
  present+=("$name")
done <"$here/binaries.txt"
install -m 0755 "$here/ilot-healthcheck" "$dest/usr/local/bin/ilot-healthcheck"
for d in robots scenarios scenes; do
  rm -rf "${dest:?}/opt/ilot/$d"
  cp -r "$src/$d" "$dest/opt/ilot/$d"
done
commit=$(git -C "$src" rev-parse --short HEAD 2>/dev/null || echo unknown)
printf 'commit=%s\nbinaries=%s\n' "$commit" "${present[*]}" >"$dest/usr/share/ilot/build-info"
echo "stage: ${present[*]} -> $dest"
