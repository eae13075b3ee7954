#!/usr/bin/env bash
# The main job on the bundled default: installs what is missing, builds, plans CGAL's elephant
# (from Debian's libcgal-demo) with an 8-plane grid, lays it out on 600 x 400 mm sheets into
# out/elephant/ (cut files per sheet, preview.pdf: sheets at 1:1 and assembly instructions),
# writes the G-code for a 600 x 400 CO2 laser and cuts every sheet on the simulated GRBL laser
# (trace: out/elephant/sim-N/grbl-trace.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
mkdir -p out
crdbrd=./build/cli/crdbrd
$crdbrd make build/testdata/data/meshes/elephant.off --grid 8 --size 200 --sheet 600x400 -o out/elephant
$crdbrd program out/elephant --profile grbl-co2-600
for program in out/elephant/sheet-*.gcode; do
  n=$(basename "$program" .gcode); n=${n#sheet-}
  $crdbrd simulate grbl --profile grbl-co2-600 --program "$program" --trace "out/elephant/sim-$n"
done
echo "preview: out/elephant/preview.pdf; simulated cut: out/elephant/sim-*/grbl-trace.png"
