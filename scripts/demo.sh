#!/usr/bin/env bash
# The main job on the bundled default: installs what is missing, builds, and plans CGAL's elephant
# (from Debian's libcgal-demo) with an 8-plane grid into out/elephant.design.json.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
mkdir -p out
./build/cli/crdbrd plan build/testdata/data/meshes/elephant.off --grid 8 --size 200 -o out/elephant.design.json
