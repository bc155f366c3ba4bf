#!/usr/bin/env bash
# Prints the first URL matching PATTERN (grep -o) that appears in FILE (a starting process's
# stderr) within 10 s; exit 1, with the file, when none does.
#
#   await_url.sh FILE PATTERN
set -euo pipefail
for _ in $(seq 100); do
  url=$(grep -o "$2" "$1" | head -1 || true)
  if [ -n "$url" ]; then
    echo "$url"
    exit 0
  fi
  sleep 0.1
done
echo "FAIL: nothing like $2 in $1:" >&2
cat "$1" >&2
exit 1
