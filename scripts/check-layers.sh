#!/usr/bin/env bash
# The layer check (docs/architecture.md, "Layers"): every source folder may include only its own
# headers and those of the folders below it. Fails, naming each upward include, when one is
# found. No exceptions list: an include that points up is a design error to fix, not to allow.
# Usage: scripts/check-layers.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# Bottom up; folders on one line are on the same level and must not include each other.
LAYERS=(
  "common"
  "geometry"
  "dynamics"
  "qp risk"
  "nlp"
  "orca planning"
  "control"
  "scenario"
  "sim"
  "io dds"
  "report"
  "distributed"
  "benchmarks"
  "apps bench examples"
)

declare -A level
for i in "${!LAYERS[@]}"; do
  for area in ${LAYERS[$i]}; do level[$area]=$i; done
done

# The folder a file belongs to: include/swarmpc/<area>/…, src/<area>/…, or a top-level folder.
area_of() {
  local f=$1
  case "$f" in
    include/swarmpc/swarmpc.h) echo "umbrella" ;;
    include/swarmpc/*/*) f=${f#include/swarmpc/}; echo "${f%%/*}" ;;
    src/*/*) f=${f#src/}; echo "${f%%/*}" ;;
    apps/* | bench/* | examples/*) echo "${f%%/*}" ;;
    *) echo "" ;;
  esac
}

violations=0
unknown=0
while IFS= read -r file; do
  from=$(area_of "$file")
  [ -z "$from" ] && continue
  [ "$from" = "umbrella" ] && continue  # the umbrella header includes every public header
  if [ -z "${level[$from]+x}" ]; then
    echo "check-layers: $file: folder '$from' is in no layer (add it to LAYERS and docs/architecture.md)"
    unknown=$((unknown + 1))
    continue
  fi
  while IFS=: read -r line inc; do
    # "swarmpc/<area>/x.h" (public) or "<area>/x.h" relative to src/ (private headers).
    inc=${inc#*\"}; inc=${inc%%\"*}
    case "$inc" in
      swarmpc/swarmpc.h) to="umbrella" ;;
      swarmpc/*/*) to=${inc#swarmpc/}; to=${to%%/*} ;;
      */*) to=${inc%%/*} ;;
      *) continue ;;  # a header beside the file
    esac
    if [ "$to" = "umbrella" ]; then
      if [ "${level[$from]}" -lt "${level[apps]}" ]; then
        echo "$file:$line: includes the umbrella header swarmpc/swarmpc.h (only apps, bench and examples may)"
        violations=$((violations + 1))
      fi
      continue
    fi
    [ -z "${level[$to]+x}" ] && continue  # not a swarmpc folder (e.g. a system header)
    [ "$to" = "$from" ] && continue
    if [ "${level[$to]}" -ge "${level[$from]}" ]; then
      echo "$file:$line: $from/ includes $inc (layer of $to/ is not below $from/)"
      violations=$((violations + 1))
    fi
  done < <(grep -n '^#include "' "$file" || true)
done < <(git ls-files 'include/*.h' 'src/*.h' 'src/*.cc' 'apps/*' 'bench/*.cc' 'examples/*')

if [ "$violations" -ne 0 ] || [ "$unknown" -ne 0 ]; then
  echo "check-layers: $violations upward includes, $unknown files in no layer"
  exit 1
fi
echo "check-layers: every include points down (${#LAYERS[@]} layers)"
