#!/usr/bin/env bash
# Every network of Sec. 5.5 on a dataset of `knityarn dataset`, then Table 5.2 and the
# Fig. 5.14 resolution ablation. Resumes: a finished network (NAME.onnx) is skipped, an
# interrupted one continues from its last epoch (NAME.pt).
#   train_all.sh DATASET MODELS [EPOCHS]     (default 25 epochs; fixed seeds)
set -euo pipefail
DATA=$1
OUT=$2
EPOCHS=${3:-25}
HERE=$(cd "$(dirname "$0")" && pwd)
PY=/usr/bin/python3  # Debian's, the one with python3-torch
train() {  # train OUTDIR NAME ARGS...
  local dir=$1 name=$2
  shift 2
  if [[ -f $dir/$name.onnx ]]; then echo "$name: done ($dir/$name.onnx)" >&2; return; fi
  "$PY" "$HERE/train.py" --data "$DATA" --out "$dir" --name "$name" --epochs "$EPOCHS" --seed 1 "$@"
}
# The networks knityarn infer combines: Reg for the raw yarn, per-parameter networks for the
# twist (alpha, alpha_ply, R_ply), the flyaway network; then the domain-gap variants.
train "$OUT" reg --kind reg
for p in fiber_pitch_mm ply_pitch_mm ply_twist_radius_mm; do train "$OUT" "param_$p" --kind param --param $p; done
train "$OUT" flyaway --kind flyaway
train "$OUT" reg_latent --kind reg_latent
train "$OUT" reg_ae --kind reg_ae
train "$OUT" reg_latent_ae --kind reg_latent_ae
"$PY" "$HERE/evaluate.py" --data "$DATA" --models "$OUT" -o "$OUT/eval.json" --markdown "$OUT/eval.md" >/dev/null
# Fig. 5.14: alpha_ply and R_ply at half and a quarter of the dataset's resolution.
for k in 2 4; do
  for p in ply_pitch_mm ply_twist_radius_mm; do
    train "$OUT/downsample$k" "param_$p" --kind param --param $p --downsample $k
  done
  "$PY" "$HERE/evaluate.py" --data "$DATA" --models "$OUT/downsample$k" --downsample $k \
    -o "$OUT/downsample$k/eval.json" --markdown "$OUT/downsample$k/eval.md" >/dev/null
done
echo "train_all: networks and evaluations in $OUT (Table 5.2: $OUT/eval.md)" >&2
