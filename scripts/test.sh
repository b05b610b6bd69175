#!/usr/bin/env bash
# Quick start 2: set everything up, build, and run the whole test suite.
# Usage: scripts/test.sh [--sanitize]   (--sanitize: the suite under ASan + UBSan, less the long
#   closed-loop flights listed below)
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
  # Under the sanitizers, the long closed-loop flights that only repeat code paths the shorter
  # flights and the unit tests already run there (the Release suite flies them all), and the
  # benchmark whose timing a sanitizer makes meaningless: about 5 minutes of CI.
  skip=(-E "^(Scenarios/OrcaMpcBuiltinTest\\.|OrcaMpcObstacleTest\\.CrossesRandomPillarFields|CentralizedClosedLoopTest\\.(RectangleSwap|HeadOn|TriangleTeams)|BenchCliTest\\.OrcaRiskCasesAreTimedAgainstTheDeterministicOne|CorridorMpcClosedLoopTest\\.CircleSwapOfSixteenArrivesWithClearance)")
fi
ctest --test-dir "$dir" --output-on-failure -j "$(nproc)" "${skip[@]}"
