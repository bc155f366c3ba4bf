#!/usr/bin/env bash
# Makes (once) the Python venv the viewer tests read with: PyPI's mcap (Foxglove's MCAP
# reader), jsonschema (Foxglove's published schemas) and websockets (a Foxglove WebSocket
# client), pinned. Exit 77 (ctest: skipped) when they cannot be installed (no package registry).
#
#   pyvenv.sh VENV_DIR
set -euo pipefail
venv=$1
packages=(mcap==1.6.0 jsonschema==4.26.0 websockets==17.4)
if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import mcap, jsonschema, websockets" \
    2>/dev/null; then
  exit 0
fi
rm -rf "$venv"
if ! python3 -m venv "$venv" >/dev/null 2>&1 ||
   ! "$venv/bin/pip" install -q --disable-pip-version-check "${packages[@]}" >/dev/null 2>&1; then
  rm -rf "$venv"
  echo "SKIP: cannot install ${packages[*]} (PyPI) into $venv"
  exit 77
fi
