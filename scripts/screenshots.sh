#!/usr/bin/env bash
# Flies scenarios and photographs their reports for the docs: docs/img/<name>-report.png (the
# HTML replay in headless Chromium) and docs/img/<name>-trajectories.png (the 3D figure).
# Usage: scripts/screenshots.sh [BUILD_DIR] [SCENARIO[:CONTROLLER]]...
#   default: build, and hexagon-swap and cube-demo when their controller is available,
#   hexagon-expand (tracking) always.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
shift || true
swarmpc="$build/swarmpc"
[ -x "$swarmpc" ] || { echo "screenshots: $swarmpc not built (scripts/build.sh)"; exit 1; }
scenarios=("$@")
if [ ${#scenarios[@]} -eq 0 ]; then
  scenarios=(hexagon-expand)
  for s in hexagon-swap cube-demo; do
    # `swarmpc scenarios` marks built-ins whose controller this build lacks.
    if "$swarmpc" scenarios | grep -E "^$s " | grep -vq "needs controller"; then scenarios+=("$s"); fi
  done
fi
mkdir -p docs/img
for entry in "${scenarios[@]}"; do
  name=${entry%%:*}
  args=()
  if [ "$entry" != "$name" ]; then args=(--controller "${entry#*:}"); fi
  out="runs/screenshots/$name"
  echo "screenshots: flying $name ${args[*]}"
  "$swarmpc" run "$name" --quiet --force --out "$out" "${args[@]}" > /dev/null
  node web/tools/screenshot.mjs "$out/report.html" "docs/img/$name-report.png" --at 0.25
  cp "$out/figures/trajectories_3d.png" "docs/img/$name-trajectories.png"
done
ls -la docs/img
