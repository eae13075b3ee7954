#!/usr/bin/env bash
# Installs what is missing, builds crdbrd and runs every test: unit tests, the CLI end to end,
# and the independent assembly check on designs planned from real meshes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 900
