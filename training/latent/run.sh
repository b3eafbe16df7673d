#!/usr/bin/env bash
# Algorithm 1 on the fabric autoencoder at the documented size: 24 knitbench photos (18 for
# training, 6 held out), an initial latent size of 32, 30 epochs of 4096 crops, the Shapley
# analysis half-way and at the end, pruning at 90, 95 and 99 % coverage, and the from-scratch
# baselines; also pruned to 8, 12 and 16 dimensions (the from-scratch decoders at 12 and 16 are
# those of bench/latent-estimators.sh).
# Resumes: knitbench keeps finished photos, algorithm1.py every finished epoch and step.
#   training/latent/run.sh PHOTOS_DIR RUN_DIR
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
PHOTOS=$1
RUN=$2
"$ROOT/build/tools/knitbench" generate -o "$PHOTOS" --preset full --count 24 --seed 2027 --spp 4
/usr/bin/python3 "$ROOT/training/latent/algorithm1.py" --data "$PHOTOS" --out "$RUN" --latent 32 --epochs 30 \
  --epoch-crops 4096 --val-photos 6 --m 2000 --coverages 0.9,0.95,0.99 --prune-sizes 8,12,16 --seed 1
"$ROOT/training/latent/figure.sh" "$RUN"
