#!/usr/bin/env bash
# ilotctl lut end to end: a sharded build merges into the bytes of a single build, info prints
# JSON with the same content hash, cobs writes the C-obstacle as an N-D uint8 NumPy array with
# exactly the LUT's C-cells, and bad input (a cell outside the grid or not a number, a typo in
# --bodies, a directory as a LUT) fails with a message and exit code 2.
set -euo pipefail
BIN="$1"
cd "$(dirname "$0")/.."
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
GRID=-0.6,-0.6,-0.2,0.05,24,24,8
"$BIN/ilotctl" lut build --robot robots/abb-irb910sc-2d.yaml --grid $GRID --out "$T/one.lut" > "$T/one.json"
for i in 0 1 2; do
  "$BIN/ilotctl" lut build --robot robots/abb-irb910sc-2d.yaml --grid $GRID --shard $i/3 --threads 1 --out "$T/s$i.lut" > /dev/null
done
"$BIN/ilotctl" lut merge --out "$T/merged.lut" "$T/s2.lut" "$T/s0.lut" "$T/s1.lut" > /dev/null
cmp "$T/one.lut" "$T/merged.lut"
"$BIN/ilotctl" lut info "$T/merged.lut" > "$T/info.json"
/usr/bin/python3 - "$T" <<'PY'
import json, sys
import numpy as np
t = sys.argv[1]
one = json.load(open(f"{t}/one.json")); info = json.load(open(f"{t}/info.json"))
assert one["content_hash"] == info["content_hash"], (one, info)
assert info["complete"] and info["cspace_dims"] == [140, 150] and info["runs"] > 0, info
PY
"$BIN/ilotctl" lut cobs --lut "$T/one.lut" --cell 18,12,4 --out "$T/c.npy" > "$T/cobs.json"
/usr/bin/python3 - "$T" <<'PY'
import json, sys
import numpy as np
t = sys.argv[1]
a = np.load(f"{t}/c.npy"); meta = json.load(open(f"{t}/cobs.json"))
assert a.dtype == np.uint8 and a.shape == (140, 150), (a.dtype, a.shape)
assert int(a.sum()) == meta["colliding_ccells"] > 0, meta
PY
set +e
"$BIN/ilotctl" lut cobs --lut "$T/one.lut" --cell 99,0,0 --out "$T/x.npy" 2> "$T/err"; rc=$?
set -e
[ "$rc" -eq 2 ] && grep -q "inside the grid" "$T/err"
# Silent defaults of old: a typo in --bodies, letters as a cell, a directory as a LUT.
set +e
"$BIN/ilotctl" lut build --robot robots/abb-irb910sc-2d.yaml --grid $GRID --bodies robto --out "$T/b.lut" 2> "$T/err3"; rc=$?
set -e
[ "$rc" -eq 2 ] && grep -q "bodies 'robto': expected all, robot or parts" "$T/err3"
[ ! -e "$T/b.lut" ]
set +e
"$BIN/ilotctl" lut cobs --lut "$T/one.lut" --cell a,b,c --out "$T/y.npy" 2> "$T/err4"; rc=$?
set -e
[ "$rc" -eq 2 ] && grep -q "'a' is not an integer" "$T/err4"
[ ! -e "$T/y.npy" ]
mkdir "$T/dir.lut"
if "$BIN/ilotctl" lut info "$T/dir.lut" 2> "$T/err5"; then echo "directory accepted as a LUT"; exit 1; fi
grep -q "is a directory" "$T/err5"
head -c 1000 "$T/one.lut" > "$T/trunc.lut"
if "$BIN/ilotctl" lut info "$T/trunc.lut" 2> "$T/err2"; then echo "truncated LUT accepted"; exit 1; fi
grep -q "truncated" "$T/err2"
echo "lut_cli_test: 1 passed, 0 failed"
