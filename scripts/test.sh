#!/usr/bin/env bash
# Quick start 2: set everything up, build, and run the whole test suite.
# Usage: scripts/test.sh [--sanitize]   (--sanitize: the library's tests under ASan + UBSan,
#   less the long closed-loop flights listed below; the tool's end-to-end tests run in Release)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
dir=build
if [ "${1:-}" = "--sanitize" ]; then
  dir=build-asan
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
fi
scripts/build.sh "$@"
skip=()
if [ "$dir" = build-asan ]; then
  # Under the sanitizers (the library's tests: scripts/build.sh), less the long closed-loop
  # flights that only repeat code paths the shorter flights and the unit tests already run
  # there (the Release suite flies them all): about 5 minutes of CI.
  skip=(-E "^(Scenarios/OrcaMpcBuiltinTest\\.|OrcaMpcObstacleTest\\.CrossesRandomPillarFields|CentralizedClosedLoopTest\\.(RectangleSwap|HeadOn|TriangleTeams)|CorridorMpcClosedLoopTest\\.CircleSwapOfSixteenArrivesWithClearance)")
fi
ctest --test-dir "$dir" --output-on-failure -j "$(nproc)" "${skip[@]}"
