#!/usr/bin/env bash
# ilot up, smoke run: the whole cell (lut-job, ilot-sim, perception, cspace, planning,
# safety-monitor, mission) on free loopback ports for a short mission on the quick (5 cm) LUT of
# the default scenario, then the report (text and JSON) and the plot must exist and be well-formed:
# the LUT came through lut-job, the mission was submitted and telemetry samples were recorded,
# separations and overrides are in range, the PNG has its signature and the plot's size. Also a
# bad command line (exit 2, nothing started), and a service killed mid-run (restarted, logged,
# reported). Usage: ilot_up_test.sh BIN_DIR
set -euo pipefail
BIN="$1"
cd "$(dirname "$0")/.."
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
set +e
"$BIN/ilot" up --cycles 0 --out "$T/bad" 2> "$T/err"; rc=$?
set -e
[ "$rc" -eq 2 ] && grep -q -- "--cycles" "$T/err" && [ ! -e "$T/bad" ]
timeout 500 "$BIN/ilot" up --quick --cycles 2 --duration-s 60 --free-ports --out "$T/out" \
  > "$T/report.txt" 2> "$T/up.err" &
UP=$!
# A crash: planning (a child of this run, found by its run's certificate directory) gets kill -9
# once the cell is up; the launcher must log it, restart it and list it in the report.
for _ in $(seq 300); do grep -q "every service SERVING" "$T/up.err" && break; sleep 1; done
sleep 3
PLANNING=$(pgrep -f -- "bin/planning --robot .* --tls-dir $T/out/certs" || true)
[ -n "$PLANNING" ] && kill -9 "$PLANNING"
set +e
wait "$UP"; rc=$?
set -e
if [ "$rc" -ne 0 ]; then
  echo "ilot up: exit $rc"; tail -40 "$T/up.err"; cat "$T/report.txt"
  for f in "$T"/out/ilot-up/*.err; do echo "== $f"; tail -5 "$f"; done
  exit 1
fi
cat "$T/report.txt"
grep -q "^== ilot up report: baxter-table" "$T/report.txt"
grep -q "^min separation" "$T/report.txt"
grep -q "planning ended (signal 9" "$T/up.err"
grep -q "^restarts .*planning (signal 9)" "$T/report.txt"
cmp "$T/out/ilot-up-report.txt" "$T/report.txt"
python3 - "$T/out" <<'PY'
import json, math, struct, sys
out = sys.argv[1]
r = json.load(open(f"{out}/ilot-up-report.json"))
assert r["scenario"] == "baxter-table", r
assert r["lut"].endswith(".lut") and r["lut_seconds"] >= 0, r
assert r["missions_submitted"] == 1 and r["tasks_total"] == 2, r
assert r["mission_state"] in ("QUEUED", "RUNNING", "HELD", "COMPLETED"), r
assert r["samples"] > 20, r   # telemetry flowed during the run
assert r["tasks_done"] == len(r["cycle_times_s"]) and all(c > 0 for c in r["cycle_times_s"]), r
assert r["min_separation_m"] is None or r["min_separation_m"] >= 0, r
assert r["reduced_speed_s"] >= 0 and r["stopped_s"] >= 0, r
assert r["duration_s"] <= 75, r
assert r["latency_ms"]["count"] > 0 and r["latency_ms"]["p50"] <= r["latency_ms"]["p99"], r
for s in r["stops"]:
    assert s["duration_s"] >= 0 and s["reason"] != "", s
png = open(r["plot"], "rb").read()
assert png[:8] == b"\x89PNG\r\n\x1a\n", png[:8]
w, h = struct.unpack(">II", png[16:24])
assert (w, h) == (1200, 860), (w, h)
print("ilot up test: ok", r["mission_state"], r["tasks_done"], "tasks,", r["samples"], "samples")
PY
