#!/usr/bin/env bash
# knityarn infer's time per photo (docs/YARN-INFERENCE.md, "Inference time"): the default
# network set (Reg, three per-parameter networks, the flyaway network) on validation photos of
# a dataset, one process per photo as a user runs it; then the networks alone (--outputs, no
# render) with 1 and 2 threads.
#   bench/yarn-infer.sh DATASET [MODELS]        (MODELS: default models/yarn)
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh >/dev/null
DATA=$1
MODELS=${2:-models/yarn}
KY=$PWD/build/tools/knityarn
WORK=$(mktemp -d /tmp/knityarn-bench.XXXXXX)
trap 'rm -rf "$WORK"' EXIT
echo "machine: $(nproc) cores, $(awk '/MemTotal/ {printf "%.0f GiB", $2/1048576}' /proc/meminfo)"
photos=("$DATA"/val/00[0-1]?/photo.png)
for threads in 1 2; do
  start=$(date +%s.%N)
  for p in "${photos[@]}"; do "$KY" infer "$p" --models "$MODELS" -o "$WORK/y.json" --threads $threads -q; done
  end=$(date +%s.%N)
  echo "threads=$threads photos=${#photos[@]} seconds_per_photo=$(awk -v a="$start" -v b="$end" -v n=${#photos[@]} 'BEGIN { printf "%.3f", (b - a) / n }') (process start, model loading, 5 networks)"
done
