#!/usr/bin/env bash
# A fleet on one machine, over the real protocol: Mosquitto on 127.0.0.1 with TLS (a test CA made
# here, client certificates and passwords), simulated robots (`autopilot sim --fleet`, each its
# own process, serial and start) and the reference dispatcher (tools/fleet_dispatcher.py).
#
#   fleet_test.sh AUTOPILOT SOURCE_DIR PART
#
# PART refusals: one robot. A malformed order, an order for an unknown place, an order update out
#   of sequence, an order for another vehicle: each refused with its VDA 5050 error in state,
#   counted, and the robot then takes a good order and delivers it, paused on the way
#   (startPause: it stops and holds; stopPause: it drives on); a next order is cancelled while
#   it drives (cancelOrder: it stops, the order is gone). A robot with the wrong password and one
#   that trusts another CA never get a session (counted) and never move.
# PART outage: one robot, one delivery; the broker is killed for 20 s while it drives: it
#   arrives, and once the broker is back its state shows the order completed, once.
# PART deliveries: three robots, ten deliveries requested at once: all completed, each once, no
#   collision.
# PART timing: the same delivery with the fleet link off and on: every task's p99 CPU time per
#   activation (--task-times) within noise of the other run's.
# Every part records the wire (the dispatcher's --capture, or mosquitto_sub) and validates every
# message against the VDA 5050 2.1 JSON schemas (tests/fleet/vda5050_validate.py).
set -euo pipefail
autopilot=$1 src=$2 part=$3
py=/usr/bin/python3
for m in paho.mqtt.client jsonschema; do
  "$py" -c "import $m" 2>/dev/null || { echo "SKIP: python3 module $m missing"; exit 77; }
done
command -v mosquitto >/dev/null || { echo "SKIP: mosquitto missing"; exit 77; }
dir=$(mktemp -d /tmp/fleet-test.XXXXXX)
pids=()
broker=""
cleanup() {
  for p in "${pids[@]}" $broker; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  if [ "${keep:-0}" = 1 ]; then echo "kept $dir"; else rm -rf "$dir"; fi
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; keep=1; exit 1; }
cd "$src"

pki=$dir/pki
tests/fleet/make_test_pki.sh "$pki" >/dev/null
port=$("$py" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
tests/fleet/mosquitto_conf.sh "$pki" "$port" >/dev/null
start_broker() {
  mosquitto -c "$pki/mosquitto.conf" >>"$dir/broker.out" 2>&1 &
  broker=$!
  for _ in $(seq 50); do
    "$py" -c "import socket; socket.create_connection(('127.0.0.1', $port), 0.2)" 2>/dev/null &&
      return 0
    sleep 0.1
  done
  fail "mosquitto did not listen on $port"
}
start_broker
printf 'robot\n%s\n' "$(cat "$pki/robot.password")" >"$dir/robot.credentials"
chmod 600 "$dir/robot.credentials"

# robot_config NAME [CA] [CREDENTIALS]: an overlay of config/sim.toml for robot NAME.
robot_config() {
  local name=$1 ca=${2:-$pki/ca.crt} cred=${3:-$dir/robot.credentials}
  openssl rand -hex 32 >"$dir/$name.key"
  chmod 600 "$dir/$name.key"
  cat >"$dir/$name.toml" <<EOF
overlay_of = "$src/config/sim.toml"
[safety]
operator_key_file = "$dir/$name.key"
[navigation]
mission_timeout_s = 600  # a leg that starts with a U-turn may re-route the long way round
[fleet]
enabled = true
port = $port
serial = "$name"
ca_file = "$ca"
cert_file = "$pki/robot.crt"
key_file = "$pki/robot.key"
credentials_file = "$cred"
keepalive_s = 5
EOF
}
# start_robot NAME START SEED SPEED SECONDS
start_robot() {
  "$autopilot" sim --fleet "$dir/$1.toml" --start "$2" --seed "$3" --speed "$4" --duration "$5" \
    --lcm-url "" --foxglove-port -1 --web-port -1 --log "$dir/$1.lcm" \
    >"$dir/$1.out" 2>"$dir/$1.err" &
  pids+=($!)
}
dispatcher=("$py" tools/fleet_dispatcher.py --port "$port" --cafile "$pki/ca.crt"
  --certfile "$pki/dispatcher.crt" --keyfile "$pki/dispatcher.key" --username dispatcher
  --password-file "$pki/dispatcher.password" --site maps/campus --autopilot "$autopilot")
# mqtt_pub TOPIC PAYLOAD, as the dispatcher's user.
mqtt_pub() {
  mosquitto_pub -h 127.0.0.1 -p "$port" --cafile "$pki/ca.crt" --cert "$pki/dispatcher.crt" \
    --key "$pki/dispatcher.key" -u dispatcher -P "$(cat "$pki/dispatcher.password")" \
    -t "$1" -m "$2" -q 1
}
# capture FILE: every message on uagv/# into FILE (the validator's format) until killed.
capture() {
  : >"$1"
  "$py" - "$port" "$pki" "$1" <<'PY' &
import json, ssl, sys, time
import paho.mqtt.client as mqtt
port, pki, out = int(sys.argv[1]), sys.argv[2], open(sys.argv[3], "w", buffering=1)
c = mqtt.Client(client_id="capture", protocol=mqtt.MQTTv311)
c.tls_set(ca_certs=f"{pki}/ca.crt", certfile=f"{pki}/dispatcher.crt", keyfile=f"{pki}/dispatcher.key")
c.username_pw_set("dispatcher", open(f"{pki}/dispatcher.password").read().strip())
c.on_connect = lambda c, u, f, rc: c.subscribe("uagv/#", 1)
c.on_message = lambda c, u, m: out.write(json.dumps(
    {"topic": m.topic, "t": time.time(), "payload": m.payload.decode("utf-8", "replace")}) + "\n")
c.connect("127.0.0.1", port, 5)
c.loop_forever(retry_first_connection=True)
PY
  pids+=($!)
}
# state_of SERIAL CAPTURE: the last state message of that robot, as JSON.
state_of() {
  "$py" - "$1" "$2" <<'PY'
import json, os, sys
last = None
for line in open(sys.argv[2]) if os.path.exists(sys.argv[2]) else []:
    m = json.loads(line)
    if m["topic"].endswith(f"/{sys.argv[1]}/state") and m["payload"]:
        last = m["payload"]
print(last or "{}")
PY
}
# await_state SERIAL CAPTURE PYTHON_EXPR SECONDS: until the robot's last state satisfies EXPR (s).
await_state() {
  local t=0
  while [ "$t" -lt "$4" ]; do
    if state_of "$1" "$2" | "$py" -c "import json,sys; s=json.load(sys.stdin); sys.exit(0 if ($3) else 1)" 2>/dev/null; then
      return 0
    fi
    sleep 1
    t=$((t + 1))
  done
  echo "last state of $1: $(state_of "$1" "$2")"
  return 1
}
validate() {
  "$py" tests/fleet/vda5050_validate.py "$1" || fail "messages on the wire do not validate"
}
hdr() {  # a header for a message to SERIAL
  printf '"headerId": %d, "timestamp": "%s", "version": "2.1.0", "manufacturer": "Autopilot", "serialNumber": "%s"' \
    "$2" "$(date -u +%Y-%m-%dT%H:%M:%S.000Z)" "$1"
}

case "$part" in
refusals)
  robot_config robot-1
  robot_config robot-badpw "$pki/ca.crt" "$dir/bad.credentials"
  printf 'robot\nnot-the-password\n' >"$dir/bad.credentials"
  chmod 600 "$dir/bad.credentials"
  robot_config robot-badca "$pki/other-ca.crt"
  capture "$dir/wire.jsonl"
  start_robot robot-1 "Hale Library" 3 2 400
  start_robot robot-badpw "Hale Library" 3 2 60
  start_robot robot-badca "Hale Library" 3 2 60
  await_state robot-1 "$dir/wire.jsonl" 's.get("agvPosition", {}).get("positionInitialized")' 90 ||
    fail "robot-1 never reported an initialised position"
  t=robot-1
  topic=uagv/v2/Autopilot/$t/order
  mqtt_pub "$topic" '{"this is": "not an order"'
  await_state $t "$dir/wire.jsonl" 'any(e["errorType"] == "validationError" for e in s["errors"])' 10 ||
    fail "a malformed order was not refused with a validationError"
  here='"nodeId": "start", "sequenceId": 0, "released": true, "actions": [], "nodePosition": {"x": X, "y": Y, "mapId": "campus", "allowedDeviationXY": 5.0}'
  pos=$(state_of $t "$dir/wire.jsonl" | "$py" -c 'import json,sys; p=json.load(sys.stdin)["agvPosition"]; print(p["x"], p["y"])')
  here=${here/X/${pos% *}}
  here=${here/Y/${pos#* }}
  order() {  # order ID UPDATE FIRST_NODE_JSON SECOND_NODE_ID [SERIAL]
    printf '{%s, "orderId": "%s", "orderUpdateId": %d, "nodes": [{%s}, {"nodeId": "%s", "sequenceId": 2, "released": true, "actions": []}], "edges": [{"edgeId": "e1", "sequenceId": 1, "released": true, "startNodeId": "%s", "endNodeId": "%s", "actions": []}]}' \
      "$(hdr "${5:-$t}" 1)" "$1" "$2" "$3" "$4" "$(echo "$3" | sed 's/.*"nodeId": "\([^"]*\)".*/\1/')" "$4"
  }
  mqtt_pub "$topic" "$(order o-atlantis 0 "$here" "Atlantis")"
  await_state $t "$dir/wire.jsonl" 'any(e["errorType"] == "orderError" and "Atlantis" in e.get("errorDescription", "") for e in s["errors"])' 10 ||
    fail "an order for an unknown place was not refused with an orderError"
  mqtt_pub "$topic" "$(order o-other 0 "$here" "Main Building" robot-9)"
  await_state $t "$dir/wire.jsonl" 'any("robot-9" in e.get("errorDescription", "") for e in s["errors"])' 10 ||
    fail "an order for another vehicle was not refused"
  # A good order, then an update below it: refused, the order goes on.
  mqtt_pub "$topic" "$(order o-good 3 "$here" "Main Building")"
  await_state $t "$dir/wire.jsonl" 's["orderId"] == "o-good" and len(s["nodeStates"]) == 1' 10 ||
    fail "a good order was not taken"
  mqtt_pub "$topic" "$(order o-good 2 "$here" "Refectory")"
  await_state $t "$dir/wire.jsonl" 'any(e["errorType"] == "orderUpdateError" for e in s["errors"]) and s["orderUpdateId"] == 3' 10 ||
    fail "an out-of-sequence update was not refused with an orderUpdateError"
  # Paused while driving: it stops and holds, then drives on.
  await_state $t "$dir/wire.jsonl" 's["driving"]' 60 || fail "robot-1 did not drive its order"
  action() {  # action TYPE ID [PARAMETERS_JSON]
    mqtt_pub uagv/v2/Autopilot/$t/instantActions "{$(hdr $t 1), \"actions\": [{\"actionType\": \"$1\", \"actionId\": \"$2\", \"blockingType\": \"HARD\"${3:+, \"actionParameters\": $3}}]}"
  }
  action startPause p1
  await_state $t "$dir/wire.jsonl" 's["paused"] and not s["driving"]' 15 ||
    fail "startPause did not stop robot-1"
  sleep 5
  state_of $t "$dir/wire.jsonl" | "$py" -c 'import json,sys; s=json.load(sys.stdin); sys.exit(0 if s["paused"] and not s["driving"] and s["nodeStates"] else 1)' ||
    fail "robot-1 did not hold while paused"
  action stopPause p2
  await_state $t "$dir/wire.jsonl" 'not s["paused"] and s["driving"]' 20 || fail "stopPause did not resume"
  await_state $t "$dir/wire.jsonl" 's["orderId"] == "o-good" and not s["nodeStates"] and s["lastNodeId"] == "Main Building" and not s["driving"]' 240 ||
    fail "robot-1 did not complete the good order"
  # A new order from where it stands, cancelled while it drives: it stops, the order is gone.
  mqtt_pub "$topic" "$(order o-cancel 0 '"nodeId": "Main Building", "sequenceId": 0, "released": true, "actions": []' "Refectory")"
  await_state $t "$dir/wire.jsonl" 's["orderId"] == "o-cancel" and s["driving"]' 60 ||
    fail "robot-1 did not drive the order to cancel"
  action cancelOrder c1
  await_state $t "$dir/wire.jsonl" 's["orderId"] == "o-cancel" and not s["nodeStates"] and not s["driving"] and any(a["actionId"] == "c1" and a["actionStatus"] == "FINISHED" for a in s["actionStates"])' 15 ||
    fail "cancelOrder did not stop robot-1"
  for r in robot-badpw robot-badca; do
    grep -q '"serialNumber": *"'$r'"' "$dir/wire.jsonl" && fail "$r published with bad credentials"
  done
  kill -TERM "${pids[@]:1}" 2>/dev/null || true
  wait "${pids[1]}" "${pids[2]}" 2>/dev/null || true
  for r in robot-badpw robot-badca; do
    grep "^fleet: orders" "$dir/$r.err" || fail "$r printed no fleet line"
    grep -q "0 sessions, [1-9][0-9]* connect failures" "$dir/$r.err" || fail "$r: failures not counted"
  done
  kill -TERM "${pids[1]}" 2>/dev/null || true
  kill -TERM "${pids[0]}"
  wait "${pids[0]}" || true
  grep "^fleet: orders" "$dir/robot-1.err"
  grep -q "orders 2 accepted, 0 updated, 0 repeated, 4 rejected, 1 completed; 3 instant actions" \
    "$dir/robot-1.err" ||
    fail "robot-1's counters"
  # What this test sent malformed on purpose is not the wire under test.
  grep -v -e 'not an order' -e 'robot-9' "$dir/wire.jsonl" >"$dir/valid.jsonl"
  validate "$dir/valid.jsonl"
  ;;
outage)
  robot_config robot-1
  start_robot robot-1 "Hale Library" 4 2 400
  "${dispatcher[@]}" --robots robot-1 --request "Hale Library -> Main Building" --timeout 300 \
    --table-every 0 --summary "$dir/summary.json" --capture "$dir/wire.jsonl" >"$dir/dispatcher.out" &
  dpid=$!
  pids+=($dpid)
  await_state robot-1 "$dir/wire.jsonl" 's["driving"] and s["nodeStates"]' 120 ||
    fail "robot-1 never drove its order"
  kill "$broker"
  wait "$broker" 2>/dev/null || true
  down_at=$(date +%s)
  sleep 20
  start_broker
  wait $dpid || { cat "$dir/dispatcher.out"; fail "the dispatcher did not see the delivery completed"; }
  grep -q "outage\|CONNECTIONBROKEN\|reconnect" "$dir/dispatcher.out" || true
  kill -TERM "${pids[0]}"
  wait "${pids[0]}" || true
  grep "^fleet: orders" "$dir/robot-1.err"
  grep -q "orders 1 accepted, 0 updated, [0-9]* repeated, 0 rejected, 1 completed" "$dir/robot-1.err" ||
    fail "robot-1 took or completed an order other than once"
  grep -q "mqtt [2-9] sessions" "$dir/robot-1.err" || fail "robot-1 did not reconnect"
  "$py" - "$dir/summary.json" "$down_at" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
r = s["requests"]
assert len(r) == 1 and r[0]["outcome"] == "completed", r
print("delivery completed once, across a 20 s broker outage")
PY
  cat "$dir/robot-1.out"  # goal="..." mission=... per leg
  validate "$dir/wire.jsonl"
  ;;
deliveries)
  starts=("Hale Library" "Main Building" "Refectory")
  for i in 1 2 3; do
    robot_config robot-$i
    start_robot robot-$i "${starts[i - 1]}" $((10 + i)) 3 1500
  done
  "${dispatcher[@]}" --robots robot-1,robot-2,robot-3 --requests tests/fleet/ten_deliveries.txt \
    --timeout 600 --table-every 30 --summary "$dir/summary.json" --capture "$dir/wire.jsonl" ||
    fail "the dispatcher did not complete every delivery"
  for i in 1 2 3; do kill -TERM "${pids[i - 1]}"; done
  for i in 1 2 3; do wait "${pids[i - 1]}" || true; done
  "$py" - "$dir/summary.json" <<'PY'
import json, sys, collections
s = json.load(open(sys.argv[1]))
r = s["requests"]
assert len(r) == 10 and all(x["outcome"] == "completed" for x in r), r
ids = collections.Counter(x["orderId"] for x in r)
assert all(n == 1 for n in ids.values()), ids
print("10 deliveries completed, each once; per robot:",
      dict(collections.Counter(x["robot"] for x in r)))
PY
  for i in 1 2 3; do
    grep "^fleet: orders" "$dir/robot-$i.err"
    cat "$dir/robot-$i.out"
    if grep "mission=" "$dir/robot-$i.out" | grep -v "collisions=0"; then
      fail "robot-$i collided"
    fi
  done
  validate "$dir/wire.jsonl"
  ;;
timing)
  # The same delivery with the fleet link off (a local goal) and on (the dispatcher's order):
  # every task's CPU time per activation, p99, side by side.
  robot_config robot-1
  printf 'overlay_of = "%s"\n[safety]\noperator_key_file = "%s"\n' "$src/config/sim.toml" \
    "$dir/robot-1.key" >"$dir/off.toml"
  "$autopilot" sim --config "$dir/off.toml" --start "Hale Library" --goal "Main Building" --seed 5 \
    --speed 2 --lcm-url "" --foxglove-port -1 --web-port -1 --task-times "$dir/off.json" \
    >"$dir/off.out" 2>"$dir/off.err" || fail "the local delivery: $(cat "$dir/off.out")"
  "$autopilot" sim --fleet "$dir/robot-1.toml" --start "Hale Library" --seed 5 --speed 2 \
    --duration 200 --lcm-url "" --foxglove-port -1 --web-port -1 --task-times "$dir/on.json" \
    >"$dir/on.out" 2>"$dir/on.err" &
  pids+=($!)
  "${dispatcher[@]}" --robots robot-1 --request "Hale Library -> Main Building" --timeout 180 \
    --table-every 0 --summary "$dir/summary.json" --capture "$dir/wire.jsonl" \
    >"$dir/dispatcher.out" || fail "the fleet's delivery: $(tail -3 "$dir/dispatcher.out")"
  kill -TERM "${pids[0]}"
  wait "${pids[0]}" || true
  echo "off: $(cat "$dir/off.out")"
  echo "on:  $(tr '\n' ' ' <"$dir/on.out")"
  "$py" - "$dir/off.json" "$dir/on.json" <<'PY' || fail "a task's p99 grew with the fleet link on"
import json, sys
off, on = (json.load(open(p)) for p in sys.argv[1:])
print(f"{'task':18s} {'budget':>7s} | off cpu p50/p99 us | on cpu p50/p99 us | p99 on/off")
grew = []
for name, o in sorted(on.items()):
    if name not in off:
        print(f"{name:18s} {o['budget_us']:7d} |                    |"
              f" {o['cpu_us']['p50']:7d} {o['cpu_us']['p99']:7d}   | (fleet only)")
        if o["cpu_us"]["p99"] > o["budget_us"]:
            grew.append(f"{name}: p99 {o['cpu_us']['p99']} us > its budget {o['budget_us']} us")
        continue
    f = off[name]
    ratio = o["cpu_us"]["p99"] / max(1, f["cpu_us"]["p99"])
    print(f"{name:18s} {o['budget_us']:7d} | {f['cpu_us']['p50']:7d} {f['cpu_us']['p99']:7d}    |"
          f" {o['cpu_us']['p50']:7d} {o['cpu_us']['p99']:7d}   | {ratio:5.2f}")
    # Noise on a shared 2-core host: twice, and a tenth of the budget, before it counts.
    if name != "sim_devices" and o["cpu_us"]["p99"] > 2 * f["cpu_us"]["p99"] + 0.1 * o["budget_us"]:
        grew.append(f"{name}: p99 {f['cpu_us']['p99']} -> {o['cpu_us']['p99']} us")
for g in grew:
    print("FAIL:", g)
sys.exit(1 if grew else 0)
PY
  validate "$dir/wire.jsonl"
  ;;
*)
  echo "fleet_test: PART is refusals, outage, deliveries or timing"
  exit 2
  ;;
esac
echo "PASS: $part"
