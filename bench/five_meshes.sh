#!/usr/bin/env bash
# The planner on the five test meshes at --grid 4 and 8 with both clipping modes, each design
# checked by the independent assembly check. Prints a Markdown table (docs/benchmarks.md).
# Usage: bench/five_meshes.sh [BUILD_DIR]   (default: build)
set -euo pipefail
B=${1:-build}
M=$B/testdata/data/meshes
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "| mesh | grid | clip | pieces | inserted area % | time (s) | check |"
echo "|---|---|---|---|---|---|---|"
for m in elephant armadillo bunny00 cow camel; do
  for g in 4 8; do
    for c in exact half-space; do
      r=$("$B/cli/crdbrd" plan "$M/$m.off" --grid "$g" --clip "$c" -o "$T/d.json" 2>/dev/null)
      pieces=$(echo "$r" | awk '/^pieces/ {print $2}' | tr -d ,)
      area=$(echo "$r" | sed -n 's/^area.*(\(.*\) %)/\1/p')
      time=$(echo "$r" | sed -n 's/^time.*total \(.*\) s/\1/p')
      if "$B/tests/assembly/crdbrd-check" "$T/d.json" --mesh "$M/$m.off" > /dev/null; then ok=pass; else ok=FAIL; fi
      echo "| $m | $g | $c | $pieces | $area | $time | $ok |"
    done
  done
done
