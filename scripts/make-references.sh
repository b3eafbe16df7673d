#!/usr/bin/env bash
# Renders the reference images of the regression tests (tests/data/regression/*.json) at high
# sample counts, with each pixel's variance of the mean: NAME.ref.exr and NAME.var.exr beside
# the scene. Run after a deliberate change of the renderer's output, and commit the results.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
SPP="${SPP:-16384}"
for scene in tests/data/regression/*.json; do
  base="${scene%.json}"
  ./build/tools/knitrender "$scene" --spp "$SPP" --seed 1 -o "$base.ref.exr" --png "/tmp/$(basename "$base").ref.png" \
    --variance "$base.var.exr"
done
