#!/usr/bin/env bash
# Installs every Debian package swarmpc needs to build and test. Idempotent: packages already
# installed are skipped, and nothing is fetched when all are present.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev            # Eigen 3.4
  coinor-libipopt-dev      # IPOPT 3.11 (MUMPS), reference NLP/QP solver
  libyaml-cpp-dev          # scenario files
  libcli11-dev             # command line
  nlohmann-json3-dev       # metrics.json
  libgtest-dev libgmock-dev googletest  # tests
  libbenchmark-dev         # benchmarks
  clang-format             # style check
)

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
