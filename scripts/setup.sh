#!/usr/bin/env bash
# Installs everything crdbrd needs to build and test on Debian 12: Debian packages, and the tests'
# G-code reader and browser driver from the npm registry.
# Safe to run again. Needs root (or sudo).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libcgal-dev libgmp-dev libmpfr-dev   # planner geometry (CGAL 5.5)
  libcgal-demo                         # test meshes: /usr/share/doc/libcgal-dev/data.tar.gz
  libboost-dev                         # Boost headers
  nlohmann-json3-dev                   # JSON (design files)
  libcli11-dev                         # command-line parsing
  libpolyclipping-dev                  # Clipper 6.4: exact integer 2D booleans and offsets
  libcairo2-dev                        # layout: PDF previews, PNG thumbnails
  libdxflib-dev                        # layout: DXF cut files
  libxml2-dev                          # layout: reading remnant SVGs
  hershey-fonts-data                   # single-stroke label font (compiled in)
  libgtest-dev libgmock-dev            # tests
  librsvg2-bin python3-ezdxf poppler-utils  # tests read the SVG, DXF and PDF back with real readers
  libbenchmark-dev                     # bench target
  libnest2d-dev libnlopt-cxx-dev       # bench: libnest2d, the nester we compare against
  hp2xx                                # tests read the HPGL programs back with an independent reader
  lpr                                  # tests: BSD lpd, an LPD server of its own, receives the Epilog jobs
  libserialport-dev libusb-1.0-0-dev   # device: serial port listing and settings, USB cutters
  libumockdev-dev umockdev             # tests: emulated USB machines under the real libusb (tests/usb)
  libsqlite3-dev                       # station: the job store (Boost.Beast/Asio come with libboost-dev)
  lib3mf-dev                           # planner: 3MF mesh input (lib3mf 1.8)
  chromium                             # tests: the station's operator page in a real browser (headless)
)
# The G-code programs are read back by cncjs' gcode-toolpath (npm) in the tests: Node.js and npm
# from Debian unless a Node.js is already there.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then PACKAGES+=(nodejs npm); fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all packages present"
fi
# The tests' G-code reader and browser driver, pinned by their package-lock.json files.
if [ ! -d tests/device/gcode/node_modules/gcode-toolpath ]; then
  echo "setup: npm ci in tests/device/gcode (gcode-toolpath)"
  npm ci --prefix tests/device/gcode --no-audit --no-fund --loglevel=error
fi
# three.js for the design editor's page (embedded in crdbrd at build time), pinned likewise.
if [ ! -d cli/editor/web/node_modules/three ]; then
  echo "setup: npm ci in cli/editor/web (three.js for the design editor's page)"
  npm ci --prefix cli/editor/web --no-audit --no-fund --loglevel=error
fi
if [ ! -d tests/station/browser/node_modules/playwright-core ]; then
  echo "setup: npm ci in tests/station/browser (playwright-core, drives Debian's chromium)"
  npm ci --prefix tests/station/browser --no-audit --no-fund --loglevel=error
fi
if [ ! -d tests/editor/browser/node_modules/playwright-core ]; then
  echo "setup: npm ci in tests/editor/browser (playwright-core, drives the editor's page in chromium)"
  npm ci --prefix tests/editor/browser --no-audit --no-fund --loglevel=error
fi
