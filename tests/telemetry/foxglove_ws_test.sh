#!/usr/bin/env bash
# `autopilot sim` with a delivery and its Foxglove server on a free port; a Foxglove WebSocket
# client (foxglove_ws_check.py, Python websockets) checks the advertised channels and schemas,
# subscribes, and decodes LocationFix, LaserScan, Grid, SceneUpdate, FrameTransforms and the
# camera's CompressedImage messages (valid against Foxglove's published schemas where
# ../shared/specs has them), while a second
# client that never reads is connected: it loses messages (counted by the server), the first
# does not wait for it. Then the client publishes: a forged command is refused and counted, an
# e-stop stops the robot. Skips (77) without the Python packages.
#
#   foxglove_ws_test.sh AUTOPILOT SOURCE_DIR VENV_DIR
set -euo pipefail
autopilot=$1 src=$2 venv=$3
"$src/tests/support/pyvenv.sh" "$venv" || exit $?
dir=$(mktemp -d)
cd "$src"
"$autopilot" sim --config config/sim.toml --goal "Main Building" --duration 90 --speed 1 \
  --foxglove-port 0 --lcm-url "" >"$dir/out" 2>"$dir/err" &
pid=$!
trap 'kill $pid 2>/dev/null || true; wait $pid 2>/dev/null || true; rm -rf "$dir"' EXIT
url=$("$src/tests/support/await_url.sh" "$dir/err" "ws://[0-9.]*:[0-9]*")
"$venv/bin/python" "$src/tests/telemetry/foxglove_ws_check.py" "$url" --slow --estop --seconds 60 \
  --image-size 320x240 \
  --schemas "$src/../shared/specs/foxglove/jsonschema"
kill -INT $pid
wait $pid || true
grep "^foxglove: .* clients" "$dir/err"
