#!/usr/bin/env bash
# The main job (README): installs what the build needs, builds, and runs a simulated delivery.
# Arguments go to `autopilot sim`. Without: Hale Library -> Main Building on the bundled campus in
# real time (watch it in Foxglove at the ws:// URL it prints), logged to sim.lcm and exported to
# sim.mcap, the mission's picture in sim.png, its line last.
set -euo pipefail
cd "$(dirname "$0")/.."

tools/install_deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
cmake --preset default >/dev/null
cmake --build --preset default -j 2 --target autopilot autopilot_msgs_jar

if [ $# -gt 0 ]; then
  exec build/default/src/app/autopilot sim "$@"
fi
status=0
build/default/src/app/autopilot sim --goal "Main Building" --speed 1 --log sim.lcm \
  --mcap sim.mcap --report sim.png >sim.line || status=$?
echo "sim.lcm, sim.mcap (Foxglove, Lichtblick), sim.png"
cat sim.line
exit $status
