#!/usr/bin/env bash
# Random planner options against the independent assembly check: random CGAL meshes, grids per
# axis, up to two oblique manual planes, thickness, clipping mode, gathering, clearance, beam.
# Prints one line per design and the number of failures (a failing design is kept in $OUT).
# Usage: bench/random_sweep.sh [BUILD_DIR] [SEED] [COUNT]   (defaults: build 7 60)
set -uo pipefail
B=${1:-build}
RANDOM=${2:-7}
COUNT=${3:-60}
M=$B/testdata/data/meshes
OUT=$(mktemp -d)
meshes=(elephant armadillo bunny00 cow camel sphere fandisk rotor dino bull horse cactus man pig triceratops)
fails=0
for i in $(seq 1 "$COUNT"); do
  m=${meshes[$((RANDOM % ${#meshes[@]}))]}
  [ -f "$M/$m.off" ] || continue
  opts="--grid $((RANDOM % 7))x$((RANDOM % 7))x$((RANDOM % 7))"
  for _ in $(seq 1 $((RANDOM % 3))); do
    nx=$(((RANDOM % 21) - 10)); ny=$(((RANDOM % 21) - 10)); nz=$(((RANDOM % 21) - 10))
    [ "$nx$ny$nz" = 000 ] && nx=1
    opts="$opts --plane $nx,$ny,$nz,$(((RANDOM % 61) - 30))"
  done
  opts="$opts --thickness $((2 + RANDOM % 5))"
  [ $((RANDOM % 3)) = 0 ] && opts="$opts --clip half-space"
  [ $((RANDOM % 4)) = 0 ] && opts="$opts --gather 1.5"
  [ $((RANDOM % 4)) = 0 ] && opts="$opts --clearance 0.3"
  [ $((RANDOM % 3)) = 0 ] && opts="$opts --beam 1"
  opts="$opts --size $((120 + RANDOM % 200))"
  d="$OUT/d$i.json"
  # shellcheck disable=SC2086
  timeout 120 "$B/cli/crdbrd" plan "$M/$m.off" $opts -o "$d" -q > "$OUT/p$i.log" 2>&1
  rc=$?
  if [ $rc != 0 ]; then
    echo "$i $m $opts: plan exit $rc: $(tail -1 "$OUT/p$i.log" | cut -c1-120)"
    case $rc in 2|5|6) ;; *) fails=$((fails + 1)) ;; esac  # usage, open mesh, nothing constructible: fine
    continue
  fi
  if report=$("$B/tests/assembly/crdbrd-check" "$d" --mesh "$M/$m.off" 2>&1); then
    echo "$i $m $opts: $(echo "$report" | sed -n 2p)"
    rm -f "$d"
  else
    echo "$i $m $opts: CHECK FAILED (design kept: $d)"
    echo "$report" | grep '\[' | head -5
    fails=$((fails + 1))
  fi
done
echo "failures: $fails"
[ $fails = 0 ]
