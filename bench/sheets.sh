#!/bin/sh
# Fewest sheets (issue 20): crdbrd's sheet nester on the tile sets of ten CGAL meshes at grids 4,
# 8 and 12, onto A4, A3, 600x400 and 12x24in sheets, against the lower bound, the 85 % density
# bound and libnest2d; every crdbrd layout judged by the independent nesting check.
#   bench/sheets.sh [extra crdbrd_bench_sheets options, e.g. --time 5 --only bunny00 --grid 8]
# Designs (planned once) and libnest2d's figures are cached in $DESIGNS (default
# /tmp/crdbrd_sheet_designs; delete it after a planner change). Output goes to stdout and to $OUT
# (default /tmp/crdbrd_sheets.txt); $THREADS nester threads (default 2).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${BUILD:-$here/../build}
out=${OUT:-/tmp/crdbrd_sheets.txt}
designs=${DESIGNS:-/tmp/crdbrd_sheet_designs}
threads=${THREADS:-2}

# Several builds may share the machine: take the build lock when flock is there.
if command -v flock >/dev/null; then
  flock /tmp/crdbrd-build.lock cmake --build "$build" --target crdbrd_bench_sheets
else
  cmake --build "$build" --target crdbrd_bench_sheets
fi

"$build/bench/crdbrd_bench_sheets" --threads "$threads" --design-dir "$designs" "$@" | tee "$out"
