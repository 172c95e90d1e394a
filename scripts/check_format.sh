#!/usr/bin/env bash
# Fails when a tracked C++ file differs from what clang-format (the project's .clang-format) makes
# of it. Run by CTest (test "format") and by hand: scripts/check_format.sh [--fix]
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.cc' '*.h')
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
if ! clang-format --dry-run -Werror "${files[@]}"; then
  echo "format: the files above are not formatted; run scripts/check_format.sh --fix" >&2
  exit 1
fi
echo "format: ${#files[@]} files formatted"
