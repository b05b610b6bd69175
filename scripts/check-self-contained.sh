#!/usr/bin/env bash
# A user's clone has nothing beside it: no tracked file of the project may read or point to a
# folder outside the repository (the development workspace's shared data). Reference data the
# tests and benchmarks use lives in the repository (tests/data/, bench/missions/).
# Usage: scripts/check-self-contained.sh   (exit 1 and the offending lines when one is found)
set -euo pipefail
cd "$(dirname "$0")/.."
pattern='\.\./shared|SHARED[_]DIR|shared[/]data/'
if hits=$(git ls-files -z | xargs -0 grep -nIE "$pattern" --); then
  echo "check-self-contained: these lines refer to files outside the repository:"
  echo "$hits"
  exit 1
fi
echo "check-self-contained: no tracked file refers outside the repository"
