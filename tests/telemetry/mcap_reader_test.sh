#!/usr/bin/env bash
# A sim delivery's log (30 s of it) written as MCAP beside the LCM log (`sim --log --mcap`) and
# exported with `autopilot export mcap`, each read back by the `mcap`
# Python package (PyPI, in a venv under the build folder, made once): summary, chunk index and
# CRCs, every message, per-topic counts equal to the LCM log's, and each message in Foxglove's
# schemas valid against Foxglove's published JSON schema where ../shared/specs has them
# (mcap_check.py). Skips (exit 77) when the packages cannot be installed (no package registry).
#
#   mcap_reader_test.sh AUTOPILOT SOURCE_DIR VENV_DIR
set -euo pipefail
autopilot=$1 src=$2 venv=$3
"$src/tests/support/pyvenv.sh" "$venv" || exit $?
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$src"
# Stopped before it arrives (exit 1): the route, costmap and local path are on by then.
"$autopilot" sim --config config/sim.toml --goal "Main Building" --duration 30 --speed 0 \
  --log "$dir/sim.lcm" --mcap "$dir/sim.mcap" >/dev/null 2>"$dir/err" || [ -s "$dir/sim.lcm" ]
grep "^mcap: " "$dir/err"
schemas=$src/../shared/specs/foxglove/jsonschema
"$venv/bin/python" "$src/tests/telemetry/mcap_check.py" "$dir/sim.lcm" "$dir/sim.mcap" "$schemas"
for compression in zstd none; do
  "$autopilot" export mcap "$dir/sim.lcm" "$dir/sim-$compression.mcap" --compression "$compression"
  "$venv/bin/python" "$src/tests/telemetry/mcap_check.py" "$dir/sim.lcm" \
    "$dir/sim-$compression.mcap" "$schemas"
done
