#!/usr/bin/env bash
# Voxel size against error (to the explicit-curve reference) and time, on bench/curve_scene.json:
# writes docs/images/curve_reference.png and docs/images/curve_reference.csv. Options are passed
# to build/bench/curve_reference (--ref-spp, --spp, --voxel-sizes).
set -euo pipefail
cd "$(dirname "$0")/.."
ninja -C build bench/curve_reference >/dev/null
out=build/bench/curve_reference_out
/usr/bin/time -f "curve_reference: %e s wall, %M kB peak" ./build/bench/curve_reference -o "$out" "$@"
cp "$out/curve_reference.png" "$out/curve_reference.csv" docs/images/
