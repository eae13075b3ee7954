#!/bin/sh
# Nesting benchmarks: libnest2d alone (per-configuration detail), then crdbrd's nester against
# libnest2d and the published best, every result judged by the independent nesting check.
#   bench/nesting.sh [BUDGET_S] [THREADS]     (defaults 60 s per instance / tile set, 2 threads)
# Design files for the sheet part: $DESIGNS (default /tmp/designs/{mesh}_g8.json when they all
# exist, else the meshes are planned in-process at grid 8). Output goes to stdout and to
# $OUT (default /tmp/crdbrd_nest). $SIMPLIFY (mm, default 0): the pieces' outlines are nested
# simplified by this much (an earlier nester took minutes to set up on 300-vertex outlines);
# 0 nests them as planned.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${BUILD:-$here/../build}
budget=${1:-60}
threads=${2:-2}
out=${OUT:-/tmp/crdbrd_nest}
simplify=${SIMPLIFY:-0}
mkdir -p "$out"

cmake --build "$build" --target crdbrd_bench_libnest2d crdbrd_bench_nesting

echo "== libnest2d on ESICUP (all configurations)"
"$build/bench/crdbrd_bench_libnest2d" --out "$out/libnest2d_figures.txt"

designs=""
for m in bunny00 elephant armadillo camel cow; do
  f=${DESIGNS:-/tmp/designs}/${m}_g8.json
  if [ -f "$f" ]; then designs="$designs --design $f"; else designs=""; break; fi
done

echo "== crdbrd nest_strip / nest_sheets vs libnest2d (budget $budget s, $threads threads)"
# shellcheck disable=SC2086
"$build/bench/crdbrd_bench_nesting" --time "$budget" --threads "$threads" --simplify "$simplify" $designs | tee "$out/bench_nesting.txt"
