#!/usr/bin/env bash
# ilotctl's ops commands against a real mission service (a process on loopback, mutual TLS; its
# peers are absent, so missions stay queued): status as a table and as JSON (exit 0 when every
# service checked is SERVING, 1 otherwise), mission submit / list / get / hold / resume / cancel /
# watch (--json parsed by Python), idempotency keys, a server-side refusal (exit 1, the gRPC code
# and the field on stderr), an unreachable server (exit 1) and bad command lines (exit 2, nothing
# sent). Usage: ilotctl_ops_test.sh BIN_DIR CERTS_DIR
set -euo pipefail
BIN="$1"
CERTS="$2"
cd "$(dirname "$0")/.."
T=$(mktemp -d)
PID=""
cleanup() { [ -n "$PID" ] && kill "$PID" 2>/dev/null && wait "$PID" 2>/dev/null; rm -rf "$T"; }
trap cleanup EXIT
[ -n "${KEEP:-}" ] && trap - EXIT
read -r P M < <(python3 -c 'import socket
s=[socket.socket() for _ in range(2)]
[x.bind(("127.0.0.1",0)) for x in s]
print(*[x.getsockname()[1] for x in s])')
ADDR=127.0.0.1:$P
DEAD=127.0.0.1:1   # nothing listens on port 1
"$BIN/mission" --scenario scenarios/baxter-table.yaml --db "$T/m.db" --listen "$ADDR" \
  --metrics-listen 127.0.0.1:$M --tls-dir "$CERTS" --planning $DEAD --controller $DEAD \
  --cspace $DEAD --safety $DEAD --perception $DEAD > "$T/mission.log" 2>&1 &
PID=$!
C=("$BIN/ilotctl")
TLS=(--tls-dir "$CERTS")
OTHERS="lut-job=$DEAD,cspace=$DEAD,planning=$DEAD,ilot-sim=$DEAD,perception=$DEAD,safety-monitor=$DEAD"
up=0
for _ in $(seq 100); do
  if "${C[@]}" status --services mission --addr mission=$ADDR "${TLS[@]}" > "$T/st.txt"; then up=1; break; fi
  sleep 0.2
done
[ "$up" = 1 ] || { cat "$T/mission.log"; exit 1; }
grep -q "^mission .*SERVING" "$T/st.txt"

# status: every service of the port table, one table; not all serving -> exit 1.
set +e
"${C[@]}" status --addr "mission=$ADDR,$OTHERS" --timeout-ms 1000 "${TLS[@]}" > "$T/all.txt"; rc=$?
"${C[@]}" status --addr "mission=$ADDR,$OTHERS" --timeout-ms 1000 --json "${TLS[@]}" > "$T/all.json"; rcj=$?
set -e
[ "$rc" -eq 1 ] && [ "$rcj" -eq 1 ]
[ "$(grep -c UNREACHABLE "$T/all.txt")" -eq 6 ]
python3 - "$T/all.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
assert d["all_serving"] is False, d
by = {s["name"]: s for s in d["services"]}
assert set(by) == {"lut-job", "cspace", "planning", "ilot-sim", "perception", "safety-monitor", "mission"}, by
assert by["mission"]["status"] == "SERVING" and by["mission"]["serving"], by["mission"]
assert all(by[n]["status"] == "UNREACHABLE" for n in by if n != "mission"), by
PY

# submit (JSON), twice with one idempotency key: the same mission, created only once.
M1=(mission --server "$ADDR" "${TLS[@]}")
"${C[@]}" "${M1[@]}" submit --pick left_bin --place right_bin --cycles 3 --key order-1 --json > "$T/s1.json"
"${C[@]}" "${M1[@]}" submit --pick left_bin --place right_bin --cycles 3 --key order-1 --json > "$T/s2.json"
"${C[@]}" "${M1[@]}" submit --tasks right_bin:left_bin,left_bin:right_bin --priority 80 > "$T/s3.txt"
grep -q "^submitted mission [0-9]* (2 tasks, QUEUED)" "$T/s3.txt"
read -r ID1 ID3 < <(python3 - "$T" <<'PY'
import json, re, sys
t = sys.argv[1]
a = json.load(open(f"{t}/s1.json")); b = json.load(open(f"{t}/s2.json"))
assert a["created"] is True and b["created"] is False, (a, b)
assert a["mission"]["id"] == b["mission"]["id"], (a, b)
m = a["mission"]
assert m["state"] == "MISSION_STATE_QUEUED" and len(m["tasks"]) == 3, m
assert m["tasks"][0]["pick_station"] == "left_bin" and m["tasks"][0]["place_station"] == "right_bin", m
n3 = re.search(r"mission (\d+)", open(f"{t}/s3.txt").read()).group(1)
print(m["id"], n3)
PY
)
# list (table and JSON), get.
"${C[@]}" "${M1[@]}" list > "$T/list.txt"
grep -q "^ID *STATE" "$T/list.txt"
grep -q "^$ID1 *QUEUED" "$T/list.txt"
"${C[@]}" "${M1[@]}" list --state queued --json > "$T/list.json"
"${C[@]}" "${M1[@]}" get "$ID1" --json > "$T/get.json"
"${C[@]}" "${M1[@]}" get "$ID1" > "$T/get.txt"
grep -q "left_bin *right_bin" "$T/get.txt"
python3 - "$T" "$ID1" "$ID3" <<'PY'
import json, sys
t, id1, id3 = sys.argv[1], sys.argv[2], sys.argv[3]
l = json.load(open(f"{t}/list.json"))
ids = sorted(m["id"] for m in l["missions"])
assert ids == sorted([id1, id3]), ids
g = json.load(open(f"{t}/get.json"))
assert g["id"] == id1 and g["priority"] == 50 and g["idempotency_key"] == "order-1", g
PY
# hold, resume, cancel.
"${C[@]}" "${M1[@]}" hold "$ID3" --reason "shift change" --json > "$T/hold.json"
"${C[@]}" "${M1[@]}" resume "$ID3" --json > "$T/resume.json"
"${C[@]}" "${M1[@]}" cancel "$ID1" --reason "not needed" --json > "$T/cancel.json"
"${C[@]}" "${M1[@]}" get "$ID1" > "$T/get2.txt"
grep -q "CANCELLED (not needed" "$T/get2.txt"
python3 - "$T" <<'PY'
import json, sys
t = sys.argv[1]
h = json.load(open(f"{t}/hold.json")); r = json.load(open(f"{t}/resume.json")); c = json.load(open(f"{t}/cancel.json"))
assert h["state"] == "MISSION_STATE_HELD" and h["held_by_operator"] and h["reason"].startswith("shift change"), h
assert r["state"] == "MISSION_STATE_QUEUED", r
assert c["state"] == "MISSION_STATE_CANCELLED" and c["reason"].startswith("not needed"), c
PY
# watch: the stored events replayed; --until-done on a cancelled mission exits 1.
"${C[@]}" "${M1[@]}" watch --count 3 --json > "$T/watch.json"
set +e
timeout 20 "${C[@]}" "${M1[@]}" watch --id "$ID1" --until-done > "$T/watch.txt"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q "CANCELLED *CANCELLED" "$T/watch.txt"
python3 - "$T/watch.json" <<'PY'
import json, sys
ev = [json.loads(l) for l in open(sys.argv[1])]
assert len(ev) == 3, ev
seq = [int(e["header"]["sequence"]) for e in ev]
assert seq == sorted(seq) and len(set(seq)) == 3, seq
assert ev[0]["type"] == "MISSION_EVENT_TYPE_SUBMITTED", ev[0]
PY
# Refused by the server: exit 1, gRPC code and the field on stderr; nothing stored.
set +e
"${C[@]}" "${M1[@]}" submit --pick nowhere --place right_bin 2> "$T/e1"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q "INVALID_ARGUMENT" "$T/e1" && grep -q "nowhere" "$T/e1"
set +e
"${C[@]}" "${M1[@]}" get 999999 2> "$T/e2"; rc=$?
set -e
[ "$rc" -eq 1 ] && grep -q "NOT_FOUND" "$T/e2"
[ "$("${C[@]}" "${M1[@]}" list --json | python3 -c 'import json,sys; print(len(json.load(sys.stdin)["missions"]))')" -eq 2 ]
# Unreachable servers: exit 1.
for cmd in "mission list --server $DEAD --timeout-ms 1000" "risk watch --server $DEAD --count 1" \
           "telemetry watch --server $DEAD --count 1" "health --server $DEAD --timeout-ms 1000"; do
  set +e
  # shellcheck disable=SC2086
  timeout 20 "${C[@]}" $cmd "${TLS[@]}" > /dev/null 2> "$T/e3"; rc=$?
  set -e
  [ "$rc" -eq 1 ] || { echo "'$cmd': exit $rc, expected 1"; cat "$T/e3"; exit 1; }
done
# Bad command lines: exit 2, a message naming what is wrong.
check2() {
  local want="$1"; shift
  set +e
  "${C[@]}" "$@" > /dev/null 2> "$T/e4"; local rc=$?
  set -e
  [ "$rc" -eq 2 ] && grep -q -- "$want" "$T/e4" || { echo "'$*': exit $rc"; cat "$T/e4"; exit 1; }
}
check2 "mission ID" mission get abc --server "$ADDR" "${TLS[@]}"
check2 "unknown sub-command 'frob'" mission frob
check2 "--pick and --place" mission submit --server "$ADDR" "${TLS[@]}"
check2 "--cycles" mission submit --pick a --place b --cycles 0
check2 "--state 'done'" mission list --state done
check2 "unknown service 'nope'" status --services nope
check2 "--addr 'x'" status --addr x
check2 "--count" risk watch --count -1
check2 "unknown sub-command 'look'" telemetry look
echo "ilotctl ops test: ok"
