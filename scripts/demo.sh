#!/usr/bin/env bash
# The main job on the bundled default: installs what is missing, builds, plans CGAL's elephant
# (from Debian's libcgal-demo) with an 8-plane grid and lays it out on 600 x 400 mm sheets into
# out/elephant/: cut files per sheet and preview.pdf (sheets at 1:1 and assembly instructions).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
mkdir -p out
./build/cli/crdbrd make build/testdata/data/meshes/elephant.off --grid 8 --size 200 --sheet 600x400 -o out/elephant
echo "preview: out/elephant/preview.pdf"
