#!/usr/bin/env bash
# Imports PanoMan .glb exports headless with Blender's own glTF importer and checks what Blender
# finds in them (scripts/blender_check.py says what is checked).
# Usage: scripts/blender-check.sh FILE.glb mesh|rig|anim [--render PNG] [--bend DEG] [--twist DEG]
# Prints one JSON line; exit 0 when every check passes, 1 when one fails, 2 on bad usage or when
# Blender is missing (scripts/install-deps.sh --tests installs Debian's blender).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [[ $# -lt 2 ]]; then
  echo "usage: scripts/blender-check.sh FILE.glb mesh|rig|anim [--render PNG] [--bend DEG] [--twist DEG]" >&2
  exit 2
fi
if [[ ! -f "$1" ]]; then
  echo "blender-check: $1: file not found" >&2
  exit 2
fi
blender="${BLENDER:-blender}"
if ! command -v "$blender" >/dev/null 2>&1; then
  echo "blender-check: blender is not installed (scripts/install-deps.sh --tests installs it)" >&2
  exit 2
fi
# Blender prints its own start-up lines on stdout; only the report (the last JSON line) is ours.
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
set +e
"$blender" -b --factory-startup --python-exit-code 1 --python "$here/blender_check.py" -- "$@" \
  >"$log" 2>&1
status=$?
set -e
report="$(grep '^{"file"' "$log" | tail -n 1 || true)"
if [[ -z "$report" ]]; then
  echo "blender-check: $1: Blender gave no report (exit $status):" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
echo "$report"
exit "$status"
