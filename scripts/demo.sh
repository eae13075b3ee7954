#!/usr/bin/env bash
# The main job on the bundled default: installs what is missing, builds, plans CGAL's elephant
# (from Debian's libcgal-demo) with an 8-plane grid, lays it out on 600 x 400 mm sheets into
# out/elephant/ (cut files per sheet, preview.pdf: sheets at 1:1 and assembly instructions),
# writes the G-code for a 600 x 400 CO2 laser and cuts every sheet on the simulated laser: the
# G-code streamed over a pseudo-terminal, as to a real machine, motion 100 times faster than real
# time; the simulator's trace is saved as out/elephant/sim-trace-N.png (.json, .svg).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
mkdir -p out
crdbrd=./build/cli/crdbrd
$crdbrd make build/testdata/data/meshes/elephant.off --grid 8 --size 200 --sheet 600x400 -o out/elephant
$crdbrd program out/elephant --profile grbl-co2-600
sheets=$(ls out/elephant/sheet-*.gcode | grep -vc resume)
for n in $(seq 1 "$sheets"); do
  $crdbrd cut out/elephant --sheet "$n" --device sim:grbl --time-scale 100
done
echo "preview: out/elephant/preview.pdf; cut on the simulated laser: out/elephant/sim-trace-*.png"
