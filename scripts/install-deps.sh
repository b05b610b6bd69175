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
  libtbb-dev               # thread pool of the decentralised controllers
  nlohmann-json3-dev       # metrics.json
  libgtest-dev libgmock-dev googletest  # tests
  libbenchmark-dev         # benchmarks
  clang-format             # style check
  libcairo2-dev fonts-dejavu-core  # report figures (SVG, PNG) and their text
  chromium                 # headless browser for the report tests
  cyclonedds-dev cyclonedds-tools  # distributed mode: Cyclone DDS (ddsc) and its IDL compiler idlc
)
# Node.js + npm bundle the report page at build time (web/). Any node ≥ 18 on PATH will do;
# Debian's packages only when there is none (a NodeSource node already ships npm, and Debian's
# npm package would conflict with it).
if ! command -v node > /dev/null 2>&1; then PACKAGES+=(nodejs); fi
if ! command -v npm > /dev/null 2>&1; then PACKAGES+=(npm); fi

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The report page's npm packages (three.js; esbuild, and the test-time playwright-core and
# @mcap/core), exactly as locked in web/package-lock.json. Skipped when already installed
# from this lock file. The build never downloads.
web="$(cd "$(dirname "$0")/.." && pwd)/web"
stamp="$web/node_modules/.swarmpc-lock"
lock_sum=$(sha256sum "$web/package-lock.json" | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$lock_sum" ]; then
  echo "install-deps: web/node_modules up to date"
else
  echo "install-deps: npm ci in web/"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$lock_sum" > "$stamp"
fi
