#!/usr/bin/env bash
# Configures and builds swarmpc. Usage: scripts/build.sh [--sanitize] [BUILD_DIR]
#   default BUILD_DIR: build (Release) or build-asan (--sanitize: ASan + UBSan at -O1).
set -euo pipefail
cd "$(dirname "$0")/.."

sanitize=OFF
build_type=Release
extra=()
dir=build
if [ "${1:-}" = "--sanitize" ]; then
  # -O1 with line tables: compiles much faster than -O2 -g and still runs the suite quickly.
  sanitize=ON; build_type=Debug; dir=build-asan; shift
  # Under the sanitizers: the library's tests (unit, closed loop, DDS, distributed). The
  # Google Benchmark programs, the examples and the command-line tool's end-to-end tests run
  # in the Release build only: they drive the same library code through subprocesses, and
  # building them twice was about a fifth of CI.
  extra=(-DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DSWARMPC_BUILD_BENCHMARKS=OFF
         -DSWARMPC_BUILD_EXAMPLES=OFF -DSWARMPC_BUILD_TOOL_TESTS=OFF)
fi
dir=${1:-$dir}
werror=OFF
if [ "${CI:-}" = "true" ]; then werror=ON; fi

mkdir -p "$dir"
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" \
  -DSWARMPC_SANITIZE="$sanitize" -DSWARMPC_WERROR="$werror" "${extra[@]}" \
  > "$dir/configure.log" 2>&1 ||
  { cat "$dir/configure.log"; exit 1; }
cmake --build "$dir" -j "$(nproc)"
