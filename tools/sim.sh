#!/usr/bin/env bash
# The main job (README): installs what the build needs, builds, and runs a simulated delivery.
# Arguments go to `autopilot sim` (default: Hale Library -> Main Building on the bundled campus,
# as fast as the machine goes, logged to sim.lcm, the mission's picture in sim.png).
set -euo pipefail
cd "$(dirname "$0")/.."

tools/install_deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
cmake --preset default >/dev/null
cmake --build --preset default -j 2 --target autopilot autopilot_msgs_jar

if [ $# -eq 0 ]; then
  set -- --goal "Main Building" --speed 0 --log sim.lcm --report sim.png
fi
exec build/default/src/app/autopilot sim "$@"
