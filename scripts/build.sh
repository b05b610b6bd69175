#!/usr/bin/env bash
# Configures and builds swarmpc. Usage: scripts/build.sh [--sanitize] [BUILD_DIR]
#   default BUILD_DIR: build (Release) or build-asan (--sanitize: ASan + UBSan, RelWithDebInfo).
set -euo pipefail
cd "$(dirname "$0")/.."

sanitize=OFF
build_type=Release
dir=build
if [ "${1:-}" = "--sanitize" ]; then
  sanitize=ON; build_type=RelWithDebInfo; dir=build-asan; shift
fi
dir=${1:-$dir}
werror=OFF
if [ "${CI:-}" = "true" ]; then werror=ON; fi

mkdir -p "$dir"
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type" \
  -DSWARMPC_SANITIZE="$sanitize" -DSWARMPC_WERROR="$werror" > "$dir/configure.log" 2>&1 ||
  { cat "$dir/configure.log"; exit 1; }
cmake --build "$dir" -j "$(nproc)"
