#!/usr/bin/env bash
# Renders the reference images of the regression tests (tests/data/regression/*.json, or the
# scenes named) at high sample counts, with each pixel's variance of the mean: NAME.ref.exr and
# NAME.var.exr beside the scene. NAME_curves.json is rendered with --curves (the explicit-curve
# reference). Run after a deliberate change of the renderer's output, and commit the results.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
SPP="${SPP:-16384}"
[ $# -gt 0 ] || set -- tests/data/regression/*.json
for scene in "$@"; do
  base="${scene%.json}"
  mode=()
  case "$base" in *_curves) mode=(--curves) ;; esac
  ./build/tools/knitrender "$scene" "${mode[@]}" --spp "$SPP" --seed 1 -o "$base.ref.exr" --png "/tmp/$(basename "$base").ref.png" \
    --variance "$base.var.exr"
done
