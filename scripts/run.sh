#!/usr/bin/env bash
# Quick start 1: set everything up, build, and fly the default scenario.
# Usage: scripts/run.sh [SCENARIO] [swarmpc run options...]   (default: hexagon-swap)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
scenario=${1:-hexagon-swap}
shift || true
exec build/swarmpc run "$scenario" "$@"
