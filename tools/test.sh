#!/usr/bin/env bash
# The test command (README, .ci/run): installs what the build needs, builds with -Werror, runs
# the unit, replay and system tests, then the core's concurrency tests under ThreadSanitizer,
# then the byte parsers, drivers, core, safety and routing tests (and the rawlog replay) under
# AddressSanitizer + UndefinedBehaviorSanitizer. The asan run leaves out the one test that opens
# OpenNI2: its driver plugins are unloaded before LeakSanitizer reports, so their allocations
# show as leaks of an unknown module that no suppression can name.
set -euo pipefail
cd "$(dirname "$0")/.."

tools/install_deps.sh
export CCACHE_DIR="${CCACHE_DIR:-$HOME/.cache/ccache}"
export CCACHE_MAXSIZE="${CCACHE_MAXSIZE:-5G}"

cmake --preset ci
cmake --build --preset ci -j 2
ctest --preset ci

cmake --preset tsan
cmake --build --preset tsan -j 2
ctest --preset tsan

cmake --preset asan
cmake --build --preset asan -j 2
ctest --preset asan
