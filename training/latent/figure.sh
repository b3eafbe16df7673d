#!/usr/bin/env bash
# The charts of an Algorithm 1 run (training/latent/algorithm1.py --out RUN), drawn by the
# project's chart tool (build/bench/chart_csv):
#   RUN/cumulative.png   cumulative Shapley contribution, half-way and at the end (seed's Fig. 9)
#   RUN/mse_half.png     held-out MSE against kept dimensions: Shapley order, random order, PCA
#   RUN/mse_end.png      the same for the fully trained model (seed's Figs. 3, 10, 13)
#   RUN/pruned.png       MSE of the pruned models and of models trained from scratch (seed's Fig. 1)
#   training/latent/figure.sh RUN
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
RUN=$1
CHART=$ROOT/build/bench/chart_csv
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
{ echo "series,x,y"; grep '^cumulative ' "$RUN/curves.csv"; } >"$T/cum.csv"
sed -i 's/^cumulative half,/half-way,/; s/^cumulative end,/end,/' "$T/cum.csv"
"$CHART" "$T/cum.csv" "$RUN/cumulative.png" --title "Cumulative Shapley contribution of the latent dimensions" \
  --x-label "dimensions kept (Shapley order)" --y-label "share of the total contribution"
for stage in half end; do
  { echo "series,x,y"; grep -E "^(Shapley order|random order \(mean\)|PCA of the codes) $stage," "$RUN/curves.csv" |
      sed "s/ $stage,/,/; s/random order (mean)/random order/"; } >"$T/$stage.csv"
  "$CHART" "$T/$stage.csv" "$RUN/mse_$stage.png" --title "Held-out MSE with the first h dimensions ($stage of the training)" \
    --x-label "dimensions kept (h), or principal components (p)" --y-label "MSE per pixel and channel"
done
/usr/bin/python3 - "$RUN/report.json" "$T/pruned.csv" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
with open(sys.argv[2], "w") as f:
    f.write("series,x,y\n")
    for row in r["rows"]:
        f.write(f"pruned (Algorithm 1),{row['k']},{row['pruned_mse']}\n")
    scratch = {row["k"]: row["scratch_mse"] for row in r["rows"]}
    scratch.update({int(k): v for k, v in r["scratch_extra"].items()})
    for k in sorted(scratch):
        f.write(f"from scratch,{k},{scratch[k]}\n")
    f.write(f"full model,{r['latent']},{r['full_mse']}\n")
PY
"$CHART" "$T/pruned.csv" "$RUN/pruned.png" --title "Pruned half-way against trained from scratch (held-out MSE)" \
  --x-label "latent dimensions" --y-label "MSE per pixel and channel"
echo "figure: wrote $RUN/cumulative.png, mse_half.png, mse_end.png, pruned.png" >&2
