#!/usr/bin/env bash
# Sets up Mitsuba 3 in a venv (build/mitsuba-venv) and compares it with knitrender on
# bench/compare_scene.json; results go to build/mitsuba-compare/. Not part of the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
source bench/mitsuba-venv.sh
# The llvm variants need an LLVM newer than Debian's default 14.
if ! dpkg-query -W -f='${Status}' libllvm19 2>/dev/null | grep -q "install ok installed"; then
  ${SUDO:-$( [ "$(id -u)" -ne 0 ] && echo sudo )} apt-get install -y -qq libllvm19
fi
export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1
"$MITSUBA_PYTHON" bench/mitsuba_compare.py --knitrender build/tools/knitrender \
  --scene bench/compare_scene.json --out build/mitsuba-compare "$@"
