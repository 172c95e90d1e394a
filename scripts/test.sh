#!/usr/bin/env bash
# Installs and builds (as scripts/setup.sh), then runs every test with CTest: unit tests,
# integration tests (services as real processes on loopback) and quick benchmark smoke runs.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cd build
ctest --output-on-failure -j "${ILOT_TEST_JOBS:-2}" --timeout 900
