#!/usr/bin/env bash
# knitscan's evaluation on rendered photos with known charts (docs/EVALUATION.md):
#   1. the benchmark set: COUNT photos (default 30) of random and named charts, seed 1;
#   2. every method and setting on it: Table 2 of the paper and the speed-against-accuracy chart;
#   3. the sweeps: each perturbation in steps, on 3 base photos, every likelihood method.
# Outputs under build/bench/knitbench/{full,sweep}. A set already generated is reused.
set -euo pipefail
cd "$(dirname "$0")/.."
out=build/bench/knitbench
count=${COUNT:-30}
bench=./build/tools/knitbench
$bench generate -o "$out/full" --count "$count" --seed 1
$bench evaluate "$out/full" --ilp-time-limit 10 \
  --configs bbsg,bbsg-map-read,bbsg-own-grid,bbsg-no-edge-lines,bbs,ncc,sad,bbsg-profile-align,bbsg-auto-templates,bbsg-pixel-read,bbs-pixel-read,ncc-window-read,sad-window-read,bbsg-paper-count,bbsg-mean-strip,bbsg-hard-rows,bbsg-u0.3,bbsg-u0.3-no-widen,bbsg-no-anchor,bbsg-no-regularize,bbsg-context,bbsg-greedy,bbsg-k5,bbsg-full-map,bbsg-gap5,bbsg-scale0.75,bbsg-scale0.5
$bench sweep -o "$out/sweep" --bases 3 --seed 7 --ilp-time-limit 10
