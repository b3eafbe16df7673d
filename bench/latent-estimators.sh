#!/usr/bin/env bash
# Shapley estimators on trained nonlinear decoders (the n = 12 and n = 16 fabric autoencoders that
# training/latent/run.sh trains from scratch), against the exact signed values: knitlatent's
# permutation and layered sampling, the shap package's Permutation and Kernel explainers at the
# same decoder evaluations per latent vector, and DASP (bench/dasp.py, PyTorch); and the seed's
# absolute contribution by knitlatent's permutation and stratified sampling against its exact values. shap runs in a
# virtual environment of its own ($SHAP_VENV, default build/venv-shap: shap 0.51.0, the newest
# for Python 3.11, and onnxruntime from PyPI; created on the first run).
#   bench/latent-estimators.sh RUN_DIR [M] [BUDGETS]     (default M = 20 latent vectors)
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=$1
M=${2:-20}
BUDGETS=${3:-100,400,1600}
SEEDS=3
KL=build/tools/knitlatent
VENV=${SHAP_VENV:-build/venv-shap}
if [[ ! -x $VENV/bin/python ]]; then
  /usr/bin/python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q shap==0.51.0 onnxruntime==1.32.0
fi
for n in 12 16; do
  D=$RUN/scratch_k${n}_decoder
  W=build/bench/latent-estimators/n$n
  rm -rf "$W"
  mkdir -p "$W"
  /usr/bin/python3 -c "import numpy as np, sys; np.save(sys.argv[2], np.load(sys.argv[1])[:int(sys.argv[3])])" \
    "$D/latents.npy" "$W/z.npy" "$M"
  "$KL" shapley "$D/decoder.onnx" "$W/z.npy" --method exact --contribution signed --per-example "$W/exact_signed.npy" \
    -o "$W/exact_signed.json" --threads 2 -q
  "$KL" shapley "$D/decoder.onnx" "$W/z.npy" --method exact -o "$W/exact_absolute.json" --threads 2 -q
  echo '{"runs": [' >"$W/runs.json"
  sep=""
  for b in ${BUDGETS//,/ }; do
    for s in $(seq 0 $((SEEDS - 1))); do
      for meth in permutation layered; do
        # Permutation: rounds of one antithetic pair per latent vector, so that the budget is
        # spent evenly; layered: rounds of 1000 coalitions.
        f=knitlatent_${meth}_${b}_$s
        batch=$((2 * n * M))
        [[ $meth == layered ]] && batch=1000
        "$KL" shapley "$D/decoder.onnx" "$W/z.npy" --method $meth --contribution signed --error 1e-6 \
          --budget $((b * M)) --batch $batch --seed $((s + 1)) --per-example "$W/$f.npy" -o "$W/$f.json" --threads 2 -q
        /usr/bin/python3 -c "import json,sys; r=json.load(open(sys.argv[1])); L=r.get('layers'); print(sys.argv[2] + json.dumps({'explainer': 'knitlatent', 'method': 'knitlatent ' + sys.argv[6], 'layers': L, 'budget': int(sys.argv[3]), 'seed': int(sys.argv[4]), 'evaluations': r['evaluations'], 'seconds': r['seconds'], 'file': sys.argv[5]}))" \
          "$W/$f.json" "$sep" "$b" "$s" "$f.npy" "$meth" >>"$W/runs.json"
        sep=","
      done
      # The seed's absolute contribution at the same budget, against its exact values.
      for meth in permutation stratified; do
        "$KL" shapley "$D/decoder.onnx" "$W/z.npy" --method $meth --error 1e-6 --budget $((b * M)) --seed $((s + 1)) \
          --reference "$W/exact_absolute.json" -o "$W/absolute_${meth}_${b}_$s.json" --threads 2 -q
      done
    done
  done
  echo ']}' >>"$W/runs.json"
  "$VENV/bin/python" bench/shap_compare.py "$D/decoder.onnx" "$W/z.npy" --budgets "$BUDGETS" --seeds $SEEDS \
    --out "$W/shap" $([[ $n == 12 ]] && echo --exact)
  /usr/bin/python3 bench/dasp.py "$RUN/scratch_k$n.pt" "$W/z.npy" -o "$W/dasp.npy" --json "$W/dasp.json"
  /usr/bin/python3 bench/estimator_errors.py "$W" "$n" "$M" | tee "$W/errors.md"
  # The absolute contribution: knitlatent's own errors against the exact values.
  /usr/bin/python3 - "$W" "$BUDGETS" "$M" <<'EOF' | tee -a "$W/errors.md"
import json, sys, statistics
w, budgets, m = sys.argv[1], sys.argv[2].split(","), int(sys.argv[3])
print("\nabsolute contribution (the seed's Eq. 2), errors relative to the largest exact value:")
print("| method | evaluations per latent vector | max error | rms error | same order |")
print("| --- | --- | --- | --- | --- |")
for meth in ("permutation", "stratified"):
    for b in budgets:
        rs = [json.load(open(f"{w}/absolute_{meth}_{b}_{s}.json")) for s in range(3)]
        print(f"| knitlatent {meth} | {statistics.mean(r['evaluations'] for r in rs) / m:.0f} | "
              f"{100 * statistics.mean(r['reference']['max_error_relative'] for r in rs):.2f} % | "
              f"{100 * statistics.mean(r['reference']['rms_error_relative'] for r in rs):.2f} % | "
              f"{sum(r['reference']['same_order'] for r in rs)}/3 |")
EOF
  build/bench/chart_csv "$W/errors.csv" "$W/errors.png" --log-x --title "Signed Shapley values, trained decoder n = $n, m = $M" \
    --x-label "decoder evaluations per latent vector" --y-label "relative RMS error of phi"
done
