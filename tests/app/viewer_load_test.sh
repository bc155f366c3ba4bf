#!/usr/bin/env bash
# Viewers do not change the robot: one delivery on the bundled campus, run twice on the same
# seed in real time. Alone (no servers), then with its Foxglove server and
# delivery page serving 5 Foxglove WebSocket clients (one slow: it never reads) and 5 pages in
# headless Chromium (viewer_load_check.py). The mission line and the log must be the same, and
# watched, every robot task's p99 CPU time per activation must stay within its budget. Reported
# and not held: the simulator's own sim_devices row (the world standing in for the devices), and
# a task this host cannot keep within its budget even alone (the budgets are the robot's; what
# is under test is what the viewers add). Prints both runs' per-task timings. Skips (77) without
# chromium-headless-shell or the Python packages.
#
#   viewer_load_test.sh AUTOPILOT SOURCE_DIR VENV_DIR
set -euo pipefail
autopilot=$1 src=$2 venv=$3
. "$src/tests/support/chromium_test.sh"
cd "$src"
mission=(sim --config config/sim.toml --goal "Main Building" --seed 1 --lcm-url "")
"$autopilot" "${mission[@]}" --speed 1 --foxglove-port -1 --web-port -1 --log "$dir/alone.lcm" \
  --task-times "$dir/alone.json" >"$dir/alone.out" 2>"$dir/alone.err"
"$autopilot" "${mission[@]}" --speed 1 --foxglove-port 0 --web-port 0 --log "$dir/watched.lcm" \
  --task-times "$dir/watched.json" >"$dir/watched.out" 2>"$dir/watched.err" &
pid=$!
ws=$("$src/tests/support/await_url.sh" "$dir/watched.err" "ws://[0-9.]*:[0-9]*")
web=$("$src/tests/support/await_url.sh" "$dir/watched.err" "http://[0-9.]*:[0-9]*/")
timeout -k 5 300 "$venv/bin/python" "$src/tests/app/viewer_load_check.py" "$ws" "$web" \
  --clients 5 --pages 5 --chromium "$chromium" --seconds 240
wait $pid
pid=""
grep "^foxglove: .* clients" "$dir/watched.err"
echo "alone:   $(cat "$dir/alone.out")"
echo "watched: $(cat "$dir/watched.out")"
cmp -s "$dir/alone.out" "$dir/watched.out" || { echo "FAIL: the mission changed"; exit 1; }
"$autopilot" compare --all "$dir/alone.lcm" "$dir/watched.lcm" >"$dir/compare" ||
  { cat "$dir/compare"; echo "FAIL: the logs differ"; exit 1; }
echo "logs: the same, every channel"
python3 - "$dir/alone.json" "$dir/watched.json" <<'PY'
import json, sys
alone, watched = (json.load(open(p)) for p in sys.argv[1:])
print(f"{'task':18s} {'budget':>7s} | alone cpu p50/p99 | watched cpu p50/p99 wall p99 | p99 ratio")
over = []
for name, w in watched.items():
    a = alone[name]
    ratio = w["cpu_us"]["p99"] / max(1, a["cpu_us"]["p99"])
    print(f"{name:18s} {w['budget_us']:7d} | {a['cpu_us']['p50']:7d} {a['cpu_us']['p99']:7d}   |"
          f" {w['cpu_us']['p50']:7d} {w['cpu_us']['p99']:7d} {w['wall_us']['p99']:8d}  |"
          f" {ratio:5.2f}")
    if name == "sim_devices":
        continue
    if a["cpu_us"]["p99"] > a["budget_us"]:
        print(f"  {name}: over its budget on this host even alone: reported, not held")
    elif w["cpu_us"]["p99"] > w["budget_us"]:
        over.append(f"{name}: p99 {w['cpu_us']['p99']} us > budget {w['budget_us']} us")
for o in over:
    print("FAIL:", o)
sys.exit(1 if over else 0)
PY
