#!/usr/bin/env bash
# The main job (README): installs what the build needs, builds, and runs `autopilot sim`.
# Arguments go to `autopilot sim` (default: 30 s in real time, logged to sim.lcm).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/install_deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
cmake --preset default >/dev/null
cmake --build --preset default -j 2 --target autopilot autopilot_msgs_jar

if [ $# -eq 0 ]; then
  set -- --duration 30 --speed 1 --log sim.lcm
fi
exec build/default/src/app/autopilot sim "$@"
