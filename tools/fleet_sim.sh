#!/usr/bin/env bash
# A simulated fleet on this machine: a local Mosquitto with TLS (a throwaway CA made in DIR), N
# simulated robots (`autopilot sim --fleet`, one process each, serials robot-1..N, starts spread
# over the site's places, seeds 1..N) in real time, and the command that runs the dispatcher
# against them. Ctrl-C stops everything; each robot's log is DIR/robot-K.lcm.
#
#   tools/fleet_sim.sh N [DIR] [-- autopilot sim options...]     (e.g. -- --site sites/montgomery)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:?usage: tools/fleet_sim.sh N [SITE_DIR]}
dir=${FLEET_DIR:-/tmp/autopilot-fleet}
extra=()
[ -n "${2:-}" ] && extra=(--site "$2")
autopilot=${AUTOPILOT:-build/default/src/app/autopilot}
[ -x "$autopilot" ] || { echo "fleet_sim: build first (cmake --build --preset default)"; exit 2; }
mkdir -p "$dir"
tests/fleet/make_test_pki.sh "$dir/pki" >/dev/null
port=${PORT:-8883}
tests/fleet/mosquitto_conf.sh "$dir/pki" "$port" >/dev/null
pids=()
trap 'kill "${pids[@]}" 2>/dev/null; wait 2>/dev/null' EXIT INT TERM
mosquitto -c "$dir/pki/mosquitto.conf" &
pids+=($!)
printf 'robot\n%s\n' "$(cat "$dir/pki/robot.password")" >"$dir/robot.credentials"
chmod 600 "$dir/robot.credentials"
mapfile -t places < <("$autopilot" places "${extra[@]}" --json |
  /usr/bin/python3 -c 'import json,sys; [print(p["name"]) for p in json.load(sys.stdin)["places"]]')
for k in $(seq "$n"); do
  openssl rand -hex 32 >"$dir/robot-$k.key"
  chmod 600 "$dir/robot-$k.key"
  cat >"$dir/robot-$k.toml" <<EOF
overlay_of = "$PWD/config/sim.toml"
[safety]
operator_key_file = "$dir/robot-$k.key"
[fleet]
enabled = true
port = $port
serial = "robot-$k"
ca_file = "$dir/pki/ca.crt"
cert_file = "$dir/pki/robot.crt"
key_file = "$dir/pki/robot.key"
credentials_file = "$dir/robot.credentials"
EOF
  start=${places[$(((k - 1) * ${#places[@]} / n))]}
  "$autopilot" sim --fleet "$dir/robot-$k.toml" --start "$start" --seed "$k" --speed 1 \
    --lcm-url "" --foxglove-port -1 --web-port -1 --log "$dir/robot-$k.lcm" "${extra[@]}" \
    >"$dir/robot-$k.out" 2>"$dir/robot-$k.err" &
  pids+=($!)
  echo "robot-$k at $start (log $dir/robot-$k.err)"
done
robots=$(seq -s, -f 'robot-%g' "$n")
cat <<EOF
broker: 127.0.0.1:$port (TLS, CA $dir/pki/ca.crt). The dispatcher:
  tools/fleet_dispatcher.py --port $port --cafile $dir/pki/ca.crt --certfile $dir/pki/dispatcher.crt \\
    --keyfile $dir/pki/dispatcher.key --username dispatcher --password-file $dir/pki/dispatcher.password \\
    --robots $robots --autopilot $autopilot ${extra[*]/--site/--site} --request "FROM -> TO"
EOF
wait
