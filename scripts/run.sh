#!/usr/bin/env bash
# The main job: installs everything, builds, then builds the reference Baxter LUT (progress bar)
# and prints its summary. Later: the simulated cell doing a mission.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
echo "== main job: reference LUT for the Baxter right arm (81x81x61 cells x 218,880 C-cells)"
build/bin/ilotctl lut build --robot robots/baxter-right.yaml --out out/baxter-right.lut
echo "== summary"
build/bin/ilotctl lut info out/baxter-right.lut
