#!/usr/bin/env bash
# The majorant grid's cell size against lookups, time and variance (docs/PERFORMANCE.md,
# "Majorant cells"): the default scene and the curve comparison's patch, each cell size three
# times in turn so that the machine's drift falls on all of them alike.
#   bench/majorant-grid.sh [--spp N]
set -euo pipefail
cd "$(dirname "$0")/.."
ninja -C build bench/majorant_grid >/dev/null
for scene in scenes/default.json bench/curve_scene.json; do
  ./build/bench/majorant_grid "$scene" --cells 8,4,2,8,4,2,8,4,2 "$@"
done
