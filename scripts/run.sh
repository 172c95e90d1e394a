#!/usr/bin/env bash
# The main job: installs everything, builds, then runs the whole simulated cell with one command:
# `ilot up` on the default scenario (baxter-table) starts every service and ilot-sim on loopback
# with development TLS certificates (out/certs), builds or reuses the reference Baxter LUT through
# lut-job (progress bar, cached in out/luts), runs a mission of pick-and-place cycles while the
# operator walks in and reaches over the table, shows live progress and ends with a report
# (out/ilot-up-report.txt, .json) and a plot (out/ilot-up.png). Ctrl-C stops everything cleanly.
# Extra arguments go to `ilot up` (e.g. --quick: the 5 cm LUT; --cycles N; --duration-s S).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
echo "== main job: ilot up --scenario scenarios/baxter-table.yaml $*"
exec build/bin/ilot up --scenario scenarios/baxter-table.yaml --cycles 3 "$@"
