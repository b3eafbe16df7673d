#!/usr/bin/env bash
# knitrender beside pbrt-v4 and Mitsuba 3 at equal error on bench/peer_scene.json
# (bench/peer_compare.py); results in build/peer-compare/ (summary.json, the images).
#   bench/peer-compare.sh [peer_compare.py options, e.g. --ref-spp 512]
# Sets up Mitsuba 3 in a venv (bench/mitsuba-venv.sh) and builds pbrt-v4 (bench/pbrt-v4.sh).
# Not part of the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
source bench/mitsuba-venv.sh
# The llvm variants need an LLVM newer than Debian's default 14.
if ! dpkg-query -W -f='${Status}' libllvm19 2>/dev/null | grep -q "install ok installed"; then
  ${SUDO:-$( [ "$(id -u)" -ne 0 ] && echo sudo )} apt-get install -y -qq libllvm19
fi
export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
pbrt=$(bench/pbrt-v4.sh)
"$MITSUBA_PYTHON" bench/peer_compare.py --knitrender build/tools/knitrender --pbrt "$pbrt" \
  --scene bench/peer_scene.json --out build/peer-compare "$@"
