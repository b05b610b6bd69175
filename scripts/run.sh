#!/usr/bin/env bash
# Quick start 1: set everything up, build, and fly the default scenario.
# Usage: scripts/run.sh [SCENARIO] [swarmpc run options...]
#   (default: hexagon-swap with the default controller, corridor-mpc)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
if [ $# -eq 0 ]; then exec build/swarmpc run hexagon-swap --controller corridor-mpc; fi
scenario=$1
shift
exec build/swarmpc run "$scenario" "$@"
