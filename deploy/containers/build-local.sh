#!/usr/bin/env bash
# Builds the ilot runtime image without a registry: the same contents as the Containerfile's
# runtime stage, from this machine's build and its Debian 12 packages, then `podman import`s it.
#   deploy/containers/build-local.sh [--bin DIR] [--tag NAME] [--rootfs DIR] [--check-only]
#                                    [--print-packages]
# 1. stage.sh lays out the executables (stripped), the health check and the data files, as the
#    Containerfile's build stage does;
# 2. every shared library the executables load (ldd), the dynamic loader and the few base tools
#    the manifests' shell commands use (sh, mkdir, ls, wc, sleep, cat, rm, env: Debian slim has
#    them; mbpoll, package mbpoll: the PLC gateway's health check) are copied from this machine;
# 3. each copied file must belong to a package of runtime-packages.txt (the Containerfile's
#    apt-get list), and the list must hold nothing more: otherwise the script fails and names
#    the package, so the two images cannot drift apart. --check-only stops here (no podman needed);
#    --print-packages prints the packages the executables need, to regenerate the list;
# 4. /etc/passwd and /etc/group with the non-root user ilot (10001), /tmp, /var/lib/ilot/{luts,
#    mission} owned by it; tar, `podman import` with the Containerfile's labels, user, workdir,
#    env, volumes and command; prints the image size.
# Defaults: --bin build/bin, --tag localhost/ilot:latest, a temporary root filesystem.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/../.." && pwd)
bin=$src/build/bin
tag=localhost/ilot:latest
rootfs=""
check_only=0
print_packages=0
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$(cd "$2" && pwd); shift 2 ;;
    --tag) tag=$2; shift 2 ;;
    --rootfs) rootfs=$2; shift 2 ;;
    --check-only) check_only=1; shift ;;
    --print-packages) print_packages=1; shift ;;
    *) echo "usage: build-local.sh [--bin DIR] [--tag NAME] [--rootfs DIR] [--check-only] [--print-packages]" >&2; exit 2 ;;
  esac
done
for tool in ldd dpkg-query tar; do
  command -v "$tool" >/dev/null || { echo "build-local: $tool is required" >&2; exit 1; }
done
start=$(date +%s)
cleanup=""
if [ -z "$rootfs" ]; then
  rootfs=$(mktemp -d /tmp/ilot-rootfs.XXXXXX)
  cleanup=$rootfs
fi
trap '[ -n "$cleanup" ] && rm -rf "$cleanup"' EXIT
rm -rf "${rootfs:?}"/*
# Merged /usr, as Debian 12.
mkdir -p "$rootfs"/usr/{bin,sbin,lib,lib64} "$rootfs/etc" "$rootfs/tmp"
for d in bin sbin lib lib64; do ln -sfn "usr/$d" "$rootfs/$d"; done

"$here/stage.sh" "$bin" "$src" "$rootfs"

base_tools=(sh dash mkdir ls wc sleep cat rm env mbpoll)
elves=()
for f in "$rootfs"/usr/local/bin/*; do
  head -c 4 "$f" | grep -q ELF && elves+=("$f")
done
for t in "${base_tools[@]}"; do
  p=$(command -v "$t")
  elves+=("$p")
done

# Every library the ELF files load, as ldd resolves it (path as the loader opens it).
libs=$(for f in "${elves[@]}"; do ldd "$f"; done | awk '
  /not found/ { print "MISSING " $1; next }
  $2 == "=>" && $3 ~ /^\// { print $3 }
  $1 ~ /^\// { print $1 }' | sort -u)
if grep -q '^MISSING' <<<"$libs"; then
  echo "build-local: libraries not found on this machine:" >&2
  grep '^MISSING' <<<"$libs" >&2
  exit 1
fi

# Copies a file to the same place in the root filesystem (directories resolved as on this
# machine, so /lib/x86_64-linux-gnu/x lands in /usr/lib/x86_64-linux-gnu/x).
place() {
  local p=$1 dir
  dir=$(realpath "$(dirname "$p")")
  mkdir -p "$rootfs$dir"
  cp -L "$p" "$rootfs$dir/$(basename "$p")"
}
tool_files=()
for t in "${base_tools[@]}"; do
  p=$(command -v "$t")
  if [ -L "$p" ]; then  # sh -> dash
    dir=$(realpath "$(dirname "$p")")
    mkdir -p "$rootfs$dir"
    ln -sfn "$(readlink "$p")" "$rootfs$dir/$(basename "$p")"
  else
    place "$p"
    tool_files+=("$p")
  fi
done
for l in $libs; do place "$l"; done

# Owner of every copied file from outside the stage (dpkg's file lists, which name either the
# /lib/... or the /usr/lib/... spelling of a path: both are looked up).
cands=$(mktemp)
for p in $libs "${tool_files[@]}"; do
  for q in "$p" "$(realpath "$p")"; do
    echo "$q"
    case "$q" in /usr/*) echo "${q#/usr}" ;; *) echo "/usr$q" ;; esac
  done
done | sort -u >"$cands"
declare -A owner=()
while read -r list path; do  # /var/lib/dpkg/info/<pkg>[:<arch>] <path>
  pkg=$(basename "$list")
  owner[$path]=${pkg%%:*}
done < <(grep -H -x -F -f "$cands" /var/lib/dpkg/info/*.list | sed 's/\.list:/ /')
rm -f "$cands"
owner_of() {
  local p=$1 q
  for q in "$p" "$(realpath "$p")"; do
    for r in "$q" "${q#/usr}" "/usr$q"; do
      [ -n "${owner[$r]:-}" ] && { echo "${owner[$r]}"; return; }
    done
  done
  echo NONE
}
want=$(grep -v -E '^\s*(#|$)' "$here/runtime-packages.txt" | sort -u || true)
owned=$(for p in $libs "${tool_files[@]}"; do echo "$(owner_of "$p") $p"; done)
needed=$(awk '$1 != "NONE" {print $1}' <<<"$owned" | sort -u)
if [ "$print_packages" = 1 ]; then
  echo "$needed"
  exit 0
fi
bad=0
while read -r pkg path; do
  if [ "$pkg" = NONE ]; then
    echo "build-local: $path belongs to no Debian package" >&2
    bad=1
  elif ! grep -qx "$pkg" <<<"$want"; then
    echo "build-local: $path is from package $pkg, which runtime-packages.txt lacks" >&2
    bad=1
  fi
done <<<"$owned"
[ "$bad" = 0 ] || exit 1
nlibs=$(wc -w <<<"$libs")
echo "build-local: ${#elves[@]} executables, $nlibs libraries from $(wc -l <<<"$needed") packages, all in runtime-packages.txt"
# The runtime list holds nothing the executables do not need (it would bloat the real image).
extra=$(comm -13 <(echo "$needed") <(echo "$want"))
if [ -n "$extra" ]; then
  echo "build-local: runtime-packages.txt lists packages no executable needs: $extra" >&2
  exit 1
fi
[ "$check_only" = 1 ] && exit 0

# Users, directories.
printf 'root:x:0:0:root:/root:/usr/sbin/nologin\nilot:x:10001:10001:ilot:/var/lib/ilot:/usr/sbin/nologin\n' >"$rootfs/etc/passwd"
printf 'root:x:0:\nilot:x:10001:\n' >"$rootfs/etc/group"
printf 'hosts: files dns\n' >"$rootfs/etc/nsswitch.conf"
chmod 1777 "$rootfs/tmp"
mkdir -p "$rootfs/var/lib/ilot/luts" "$rootfs/var/lib/ilot/mission" "$rootfs/etc/ilot/tls"
chown -R 10001:10001 "$rootfs/var/lib/ilot"

command -v podman >/dev/null || { echo "build-local: podman is not installed (root filesystem checked: $rootfs)" >&2; exit 1; }
version=$(git -C "$src" describe --always --dirty 2>/dev/null || echo dev)
revision=$(git -C "$src" rev-parse HEAD 2>/dev/null || echo unknown)
tar -C "$rootfs" --numeric-owner -cf - . | podman import \
  --change "LABEL org.opencontainers.image.title=ilot" \
  --change "LABEL org.opencontainers.image.version=$version" \
  --change "LABEL org.opencontainers.image.revision=$revision" \
  --change "LABEL org.opencontainers.image.base.name=scratch (build-local.sh: Debian 12 files)" \
  --change "ENV ILOT_TLS_DIR=/etc/ilot/tls" \
  --change "ENV PATH=/usr/local/bin:/usr/bin:/bin" \
  --change "WORKDIR /opt/ilot" \
  --change "USER 10001:10001" \
  --change "STOPSIGNAL SIGTERM" \
  --change 'CMD ["/usr/local/bin/ilotctl"]' \
  --quiet - "$tag" >/dev/null
size=$(podman image inspect --format '{{.Size}}' "$tag")
echo "build-local: image $tag: $((size / 1024 / 1024)) MiB ($size bytes), rootfs $(du -sm "$rootfs" | cut -f1) MiB, built in $(( $(date +%s) - start )) s"
