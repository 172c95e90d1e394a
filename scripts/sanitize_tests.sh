#!/usr/bin/env bash
# Builds the common/ unit tests with GCC under AddressSanitizer + UndefinedBehaviorSanitizer in
# build-asan/ and runs them (tests/fuzz/README.md). Any report fails the test that made it.
#   scripts/sanitize_tests.sh [--jobs J] [TEST...]      (default: every common/ unit test)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=1
tests=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --jobs) jobs=$2; shift 2 ;;
    -*) echo "sanitize_tests.sh: unknown option $1" >&2; exit 2 ;;
    *) tests+=("$1"); shift ;;
  esac
done
if [[ ${#tests[@]} -eq 0 ]]; then
  mapfile -t tests < <(grep -ho 'ilot_test(NAME [a-z_0-9]*' common/*/CMakeLists.txt | awk '{print $2}')
fi
dir=build-asan
san="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-/work} CCACHE_DIR=${CCACHE_DIR:-/work/.ccache}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
mkdir -p "$dir"
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_C_FLAGS="$san" -DCMAKE_CXX_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="$san" \
  >"$dir/configure.log" 2>&1 || { cat "$dir/configure.log" >&2; exit 1; }
nice cmake --build "$dir" -j "$jobs" --target "${tests[@]}"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
regex="^($(IFS='|'; echo "${tests[*]}"))\$"
ctest --test-dir "$dir" -R "$regex" --output-on-failure --timeout 1800
