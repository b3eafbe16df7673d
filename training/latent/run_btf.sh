#!/usr/bin/env bash
# The neural BTF of the knit materials of scenes/btf (docs/btf-format.md), each with its latent
# size chosen by Algorithm 1: captured by knitrender (151 x 151 light and view pairs), then the
# Rainer et al. 2019 model (training/latent/neuralbtf.py) with an initial latent size of 32,
# 20 epochs (each passes over every texel's 22 801 pairs once in expectation), the Shapley
# analysis half-way and at the end, pruning at 95 and 99 % coverage, and models of the chosen
# sizes and of 4, 8 (Rainer's fixed choice) and 16 dimensions trained from scratch for the MSE
# against latent size; the report holds the compression against the raw BTF and against PCA
# at the same error.
# Resumes: a capture keeps its finished views, algorithm1.py every finished epoch and step.
#   training/latent/run_btf.sh CAPTURES_DIR RUN_DIR [MATERIAL...]   (default: all three)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
CAP=$1
RUN=$2
shift 2
MATERIALS=("$@")
[ ${#MATERIALS[@]} -gt 0 ] || MATERIALS=(stockinette_smooth garter_hairy seed)
mkdir -p "$CAP" "$RUN"
# PyTorch's threads do the parallel work; OpenBLAS's own threads beneath them only contend.
export OPENBLAS_NUM_THREADS=1
for m in "${MATERIALS[@]}"; do
  if [ ! -f "$CAP/$m.npy" ]; then
    "$ROOT/build/tools/knitrender" --btf "$ROOT/scenes/btf/$m.btf.json" -o "$CAP/$m.npy" --variance "$CAP/$m.var.npy"
  fi
  /usr/bin/python3 "$ROOT/training/latent/algorithm1.py" --task btf --data "$CAP/$m.npy" --variance "$CAP/$m.var.npy" \
    --out "$RUN/$m" --latent 32 --epochs 20 --val-pairs 512 --random-orders 4 --coverages 0.95,0.99 \
    --scratch-sizes 4,8,16 --seed 1
  "$ROOT/training/latent/figure.sh" "$RUN/$m"
done
