#!/usr/bin/env bash
# Renders the default scene (a 12x12 stockinette patch) to out/default.exr and out/default.png,
# installing and building whatever is missing first. Extra arguments go to knitrender.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
mkdir -p out
./build/tools/knitrender scenes/default.json -o out/default.exr "$@"
