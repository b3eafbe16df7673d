#!/usr/bin/env bash
# The BTF surface against the volume at several distances (bench/btf_lod.cpp), on the
# stockinette of scenes/btf/stockinette_smooth.json and its committed neural BTF
# (models/btf/stockinette_smooth): writes docs/images/btf_lod_error.png, btf_lod_time.png and
# btf_lod.csv. Options are passed on (--widths, --spp, --ref-spp, --threads, --scene, --model).
set -euo pipefail
cd "$(dirname "$0")/.."
ninja -C build bench/btf_lod >/dev/null
out=build/bench/btf_lod_out
/usr/bin/time -f "btf_lod: %e s wall, %M kB peak" ./build/bench/btf_lod --scene scenes/btf/stockinette_smooth.json \
  --model models/btf/stockinette_smooth -o "$out" "$@"
cp "$out/btf_lod_error.png" "$out/btf_lod_time.png" "$out/btf_lod.csv" docs/images/
