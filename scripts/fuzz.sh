#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz in a separate clang-14 tree (build-fuzz/: libraries
# with -fsanitize=fuzzer-no-link,address,undefined, fuzzers linked with
# -fsanitize=fuzzer,address,undefined) and runs each one for N seconds on a copy of its seed
# corpus (tests/fuzz/corpus/<target>). Any crash, leak, UB report or timeout fails the run; the
# reproducer is left in build-fuzz/artifacts/. See tests/fuzz/README.md.
#   scripts/fuzz.sh [--seconds N] [--jobs J] [--build-only] [--dir DIR] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
seconds=20
jobs=1
build_only=0
dir=$src/build-fuzz
targets=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --seconds) seconds=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --build-only) build_only=1; shift ;;
    --dir) dir=$2; shift 2 ;;
    -h|--help) sed -n 2,7p "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[[ $seconds =~ ^[0-9]+$ && $seconds -gt 0 ]] || { echo "fuzz.sh: --seconds wants a positive integer" >&2; exit 2; }
[[ $jobs =~ ^[0-9]+$ && $jobs -gt 0 ]] || { echo "fuzz.sh: --jobs wants a positive integer" >&2; exit 2; }
command -v clang++-14 >/dev/null || { echo "fuzz.sh: clang++-14 missing (apt-get install -y clang-14 libclang-rt-14-dev)" >&2; exit 1; }

# Every fuzz target (tests/fuzz/<name>_fuzz.cc); the CMake list in tests/fuzz/CMakeLists.txt.
all=()
for f in "$src"/tests/fuzz/*_fuzz.cc; do all+=("$(basename "${f%.cc}")"); done
[[ ${#targets[@]} -gt 0 ]] || targets=("${all[@]}")

san="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-/work} CCACHE_DIR=${CCACHE_DIR:-/work/.ccache}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
t0=$(date +%s)
mkdir -p "$dir"
# Configured every time (a few seconds), so that a change of the flags below reaches the tree.
{
  CC=clang-14 CXX=clang++-14 cmake -S "$src" -B "$dir" -G Ninja -DILOT_FUZZ=ON -DILOT_FUZZ_SMOKE=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DCMAKE_C_FLAGS="-fsanitize=fuzzer-no-link $san" \
    -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link $san -Wno-unknown-warning-option" \
    -DCMAKE_EXE_LINKER_FLAGS="$san" >"$dir/configure.log" 2>&1 \
    || { cat "$dir/configure.log" >&2; exit 1; }
}
nice cmake --build "$dir" -j "$jobs" --target "${targets[@]}"
t1=$(date +%s)
echo "fuzz.sh: build $((t1 - t0)) s"
[[ $build_only == 1 ]] && exit 0

mkdir -p "$dir/artifacts"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
for t in "${targets[@]}"; do
  work=$dir/corpus/$t
  mkdir -p "$work"
  # The seeds join the working corpus (which keeps what earlier runs found).
  [[ -d $src/tests/fuzz/corpus/$t ]] && cp -n "$src"/tests/fuzz/corpus/$t/* "$work"/ 2>/dev/null || true
  dict=()
  [[ -f $src/tests/fuzz/$t.dict ]] && dict=(-dict="$src/tests/fuzz/$t.dict")
  [[ -f $src/tests/fuzz/yaml.dict && $t == *yaml* ]] && dict=(-dict="$src/tests/fuzz/yaml.dict")
  log=$dir/$t.log
  # Run from the source tree: targets read the shipped robot files by relative path.
  if "$dir/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -print_final_stats=1 -artifact_prefix="$dir/artifacts/$t-" "${dict[@]}" "$work" \
       >"$log" 2>&1; then
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    echo "fuzz.sh: $t ok: $execs execs ($rate/s), $cov, corpus $(ls "$work" | wc -l)"
  else
    echo "fuzz.sh: $t FAILED (log $log):" >&2
    grep -E 'ERROR|runtime error|SUMMARY|Test unit written' "$log" | head -20 >&2 || tail -30 "$log" >&2
    failed+=("$t")
  fi
done
echo "fuzz.sh: total $(( $(date +%s) - t0 )) s"
[[ ${#failed[@]} -eq 0 ]] || { echo "fuzz.sh: failed: ${failed[*]}" >&2; exit 1; }
