#!/usr/bin/env bash
# Algorithm 1 end to end at a tiny size, under Debian's Python, with exact Shapley values by
# knitlatent half-way and at the end, pruning, the resumed and the from-scratch runs:
#   fabric: knitbench's CI photos and a fabric autoencoder of 8 latent dimensions, 4 epochs;
#   btf:    knitrender's CI capture (scenes/btf/ci.btf.json) and a neural BTF of 8 dimensions.
# Then what must hold: the pruned network decodes what the half-way one decodes with the other
# dimensions at 0, the curves agree where they must (nothing kept, everything kept), the order
# is the values' order, k covers its share, and a second run resumes instead of training again;
# for the BTF, the compression table's PCA sizes are the fewest components at each error.
#   algorithm1_test.sh KNITBENCH KNITLATENT WORKDIR [fabric | btf KNITRENDER]
set -euo pipefail
KB=$1
KL=$2
W=$3
TASK=${4:-fabric}
HERE=$(cd "$(dirname "$0")" && pwd)
A1=$HERE/../../training/latent/algorithm1.py
rm -rf "$W"
mkdir -p "$W"
if [ "$TASK" = btf ]; then
  cp "$HERE/../../scenes/btf/ci.btf.json" "$HERE/../../scenes/btf/seed.json" "$W/"
  "$5" --btf "$W/ci.btf.json" -o "$W/ci.npy" --variance "$W/ci.var.npy" -q
  ARGS=(--task btf --data "$W/ci.npy" --variance "$W/ci.var.npy" --pairs 16 --val-pairs 36 --shapley-pairs 8 --m 40 --batch 16)
  EPOCHS=20  # 3 steps an epoch on the 48 texels
else
  "$KB" generate -o "$W/photos" --preset ci --count 3 --seed 4 -q
  ARGS=(--data "$W/photos" --epoch-crops 128 --batch 32 --val-photos 1 --m 40)
  EPOCHS=4
fi
run() {
  /usr/bin/python3 "$A1" "${ARGS[@]}" --out "$W/run" --knitlatent "$KL" --latent 8 --epochs "$EPOCHS" \
    --method exact --coverages 0.8,0.99 --prune-sizes 2 --scratch-sizes 3 --random-orders 2 \
    --threads 1 --quiet-shapley 2>"$W/log"
}
run
/usr/bin/python3 - "$W/run" "$EPOCHS" <<'EOF'
import json, os, sys
d = sys.argv[1]
E = int(sys.argv[2])
fail = lambda msg: sys.exit("FAIL: " + msg)
rep = json.load(open(f"{d}/report.json"))
for stage in ("half", "end"):
    v = json.load(open(f"{d}/analysis_{stage}/values.json"))
    c = json.load(open(f"{d}/analysis_{stage}/curves.json"))
    if v["method"] != "exact" or v["n"] != 8 or v["m"] != 40:
        fail(f"{stage}: values of another analysis: {v['method']} n={v['n']} m={v['m']}")
    vals = v["values"]
    if any(vals[a] < vals[b] for a, b in zip(v["order"], v["order"][1:])):
        fail(f"{stage}: the order is not by decreasing value")
    # Nothing kept: every curve decodes the zero vector; everything kept: the model itself.
    if abs(c["shapley"][0] - c["random_mean"][0]) > 1e-9 or abs(c["shapley"][8] - c["random_mean"][8]) > 1e-9:
        fail(f"{stage}: Shapley and random curves differ with none or all kept: {c['shapley']} {c['random_mean']}")
    if abs(c["pca"][8] - c["shapley"][8]) > 1e-6 * max(1.0, c["shapley"][8]):
        fail(f"{stage}: all principal components do not reconstruct the codes: {c['pca'][8]} vs {c['shapley'][8]}")
    if not c["shapley"][8] < c["shapley"][0]:
        fail(f"{stage}: keeping every dimension does not beat keeping none")
    for share, k in rep[stage]["k"].items():
        cum = v["cumulative"]
        if cum[k - 1] < float(share) - 1e-12 or (k > 1 and cum[k - 2] >= float(share) - 1e-12):
            fail(f"{stage}: k = {k} is not the smallest covering {share}: {cum}")
    if not os.path.getsize(f"{d}/analysis_{stage}/cumulative.png"):
        fail(f"{stage}: no chart")
end_mse = rep["full_mse"]
full = json.load(open(f"{d}/analysis_end/curves.json"))["shapley"][8]
if abs(full - end_mse) > 1e-6 * end_mse:
    fail(f"the end analysis's full curve {full} is not the model's held-out MSE {end_mse}")
if not rep["rows"]:
    fail("no pruned row")
for r in rep["rows"]:
    if r["pruning_gap"] > 1e-5:
        fail(f"k = {r['k']}: the pruned network differs from the masked one by {r['pruning_gap']}")
    import torch
    ck = torch.load(f"{d}/pruned_k{r['k']}.pt")
    epochs = [h["epoch"] for h in ck["record"]["history"]]
    if epochs != list(range(E // 2 + 1, E + 1)) or ck["net"]["to_z.weight"].shape[0] != r["k"]:
        fail(f"k = {r['k']}: the pruned run trained epochs {epochs} with {ck['net']['to_z.weight'].shape[0]} dimensions")
if "3" not in rep["scratch_extra"] and 3 not in [r["k"] for r in rep["rows"]]:
    fail("no from-scratch model of size 3")
if not os.path.exists(f"{d}/scratch_k3_decoder/decoder.onnx"):
    fail("no exported decoder of the from-scratch size 3")
if rep["task"] == "btf":
    if not rep["noise_mse"] > 0:
        fail(f"no noise floor from the capture's variance: {rep['noise_mse']}")
    comp = rep["compression"]
    pca = comp["pca_mse"]
    if any(b > a + 1e-12 for a, b in zip(pca, pca[1:])) or pca[-1] > 1e-9:
        fail(f"the PCA errors do not fall to 0 with every component: {pca}")
    for r in comp["rows"]:
        c = r["pca_components"]
        if pca[c] > r["mse"] or (c > 0 and pca[c - 1] <= r["mse"]):
            fail(f"k = {r['k']}: {c} components are not the fewest at MSE {r['mse']}: {pca}")
        if abs(r["ratio_raw"] - comp["raw_floats"] / r["neural_floats"]) > 1e-9:
            fail(f"k = {r['k']}: storage {r['neural_floats']} floats against {comp['raw_floats']} raw")
print("algorithm1 report:", [(r["k"], round(r["pruned_vs_scratch"], 3)) for r in rep["rows"]])
EOF
# A second run finds every step done: no epoch is trained again.
before=$(stat -c %Y "$W/run/report.json")
run
grep -q "epoch [0-9]*/$EPOCHS train" "$W/log" && { echo "FAIL: the second run trained again: $(cat "$W/log")" >&2; exit 1; }
echo "PASS: Algorithm 1 prunes exactly, its curves and k are consistent, and it resumes"
