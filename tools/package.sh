#!/usr/bin/env bash
# Builds the Debian package of this machine's architecture: build/default/autopilot_<version>_<arch>.deb
# (the binary stripped, its dependencies from dpkg-shlibdeps). Install it on the robot with
#   sudo apt install ./autopilot_<version>_<arch>.deb
# then edit /etc/autopilot/robot.toml (kept across upgrades) and run `autopilot doctor`.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/install_deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
cmake --preset default >/dev/null
cmake --build --preset default -j 2
(cd build/default && cpack -G DEB)
ls build/default/autopilot_*.deb
