#!/usr/bin/env bash
# The memory estimate of the scenes' builds against what the builds used (docs/PERFORMANCE.md,
# "Memory budgets"): one process per scene and voxel size, so each peak is its own.
#   bench/budget-estimate.sh [OUT.csv]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-/dev/stdout}"
{
  echo "scene,voxel_mm,yarn_mm_estimate,yarn_mm_built,vertices_estimate,vertices_built,blocks_estimate,leaves_built,peak_bytes_estimate,rss_growth_bytes,rss_peak_bytes,structure_bytes"
  for s in default seed garter stripes cord yarn_photo; do
    for v in "" 0.05 0.03; do ./build/bench/budget_estimate "scenes/$s.json" $v; done
  done
  for s in default cord; do ./build/bench/budget_estimate "scenes/$s.json" curves; done
} > "$out"
