#!/usr/bin/env bash
# `autopilot sim --goals-from-web` with an operator key and token; the delivery page in headless
# Chromium (web_page_check.py): places on the map, a tap on a place refused without the token,
# sent with it and the robot arrives, a second goal stopped by STOP; the refusal counted. Screenshots in
# a temp folder (committed nowhere). Skips (77) without chromium-headless-shell or the Python
# packages.
#
#   web_page_test.sh AUTOPILOT SOURCE_DIR VENV_DIR
set -euo pipefail
autopilot=$1 src=$2 venv=$3
. "$src/tests/support/chromium_test.sh"
python3 -c "import secrets; print(secrets.token_hex(32))" >"$dir/operator.key"
python3 -c "import secrets; print(secrets.token_hex(32))" >"$dir/token"
chmod 600 "$dir/operator.key" "$dir/token"
# An overlay of sim.toml with the key and the token (the overlay names sim.toml by path).
cat >"$dir/web.toml" <<TOML
overlay_of = "$src/config/sim.toml"
[safety]
operator_key_file = "$dir/operator.key"
[web]
token_file = "$dir/token"
TOML
cd "$src"
"$autopilot" sim --config "$dir/web.toml" --goals-from-web --web-port 0 --foxglove-port -1 \
  --speed 2 --duration 400 --lcm-url "" >"$dir/out" 2>"$dir/err" &
pid=$!
url=$("$src/tests/support/await_url.sh" "$dir/err" "http://[0-9.]*:[0-9]*/")
timeout -k 5 240 "$venv/bin/python" "$src/tests/app/web_page_check.py" "$url" \
  "$(cat "$dir/token")" "$dir" --chromium "$chromium"
[ -z "${WEB_SHOTS:-}" ] || cp "$dir"/*.png "$WEB_SHOTS"/
kill -INT $pid
wait $pid || true
pid=""
grep "^web: .*refused" "$dir/err"
grep -q "^web: 2 goals sent, 1 e-stops, 1 refused" "$dir/err" ||
  { echo "FAIL: the robot's counts differ"; exit 1; }
grep -q 'goal="Main Building" mission=arrived' "$dir/out" ||
  { echo "FAIL: no arrival at Main Building"; cat "$dir/out"; exit 1; }
