#!/usr/bin/env bash
# The yarn-inference pipeline end to end at the CI preset: `knityarn dataset --preset ci`
# rendered by knitfarm, every network kind of Sec. 5.5 trained for two epochs by
# training/yarn/train.py under Debian's Python, exported to ONNX, and evaluated.
#   make_models.sh KNITYARN OUTDIR      (OUTDIR/dataset, OUTDIR/models, OUTDIR/eval.json)
set -euo pipefail
KY=$1
OUT=$2
TOOLS=$(dirname "$KY")
TRAIN=$(cd "$(dirname "$0")/../../training/yarn" && pwd)
rm -rf "$OUT"
mkdir -p "$OUT"
"$KY" dataset --preset ci --seed 3 -o "$OUT/dataset"
"$TOOLS/knitfarm" run "$OUT/dataset" -j 2 --quiet
run() { /usr/bin/python3 "$TRAIN/train.py" --data "$OUT/dataset" --out "$OUT/models" --epochs 2 --batch 2 --threads 1 "$@"; }
run --kind reg
run --kind reg_latent
run --kind reg_ae
run --kind reg_latent_ae
run --kind flyaway
for p in fiber_pitch_mm ply_pitch_mm ply_twist_radius_mm; do run --kind param --param $p; done
/usr/bin/python3 "$TRAIN/evaluate.py" --data "$OUT/dataset" --models "$OUT/models" -o "$OUT/eval.json" >/dev/null
