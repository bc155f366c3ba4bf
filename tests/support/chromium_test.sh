# Sourced by a system test of the delivery page, with autopilot, src and venv set: skips (exit
# 77) without chromium-headless-shell or the Python packages; sets `chromium`, a temp `dir`
# removed at exit, and `pid`, the autopilot it starts, killed at exit if still running.
export PYTHONDONTWRITEBYTECODE=1  # the checks import each other from the source tree
chromium=$(command -v chromium-headless-shell || true)
[ -n "$chromium" ] || { echo "SKIP: no chromium-headless-shell (apt install chromium-headless-shell)"; exit 77; }
"$src/tests/support/pyvenv.sh" "$venv" || exit $?
dir=$(mktemp -d)
pid=""
trap '[ -n "$pid" ] && kill $pid 2>/dev/null; wait 2>/dev/null; rm -rf "$dir"' EXIT
