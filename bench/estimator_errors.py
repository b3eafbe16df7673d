#!/usr/bin/python3
"""Errors of Shapley estimators against the exact signed values, for bench/latent-estimators.sh.

  estimator_errors.py DIR N M

Reads DIR/exact_signed.npy (knitlatent --method exact --contribution signed --per-example) and
every DIR/{knitlatent_permutation,shap_permutation,shap_kernel}_{budget}_{seed}.npy and
DIR/dasp.npy (all of shape (m * n, outputs)), with their evaluations and seconds from
DIR/runs.json (knitlatent), DIR/shap/shap.json and DIR/dasp.json. Per run:
  - phi error: the root-mean-square error of phi_ic(z) over all (z, i, c), relative to the
    root-mean-square of the exact phi_ic(z);
  - value error: the largest error of the global importance 1/m sum_z sum_c |phi_ic(z)| (what
    knitlatent orders by), relative to the largest value;
  - order: whether the importance order equals the exact one, and Kendall's tau to it.
Prints a markdown table (mean over seeds) and writes DIR/errors.json and DIR/errors.csv
(series, evaluations per latent vector, phi error) for the chart.
"""
import glob
import json
import os
import sys

import numpy as np


def kendall(a, b):
    n = len(a)
    s = 0
    for i in range(n):
        for j in range(i + 1, n):
            s += np.sign(a[i] - a[j]) * np.sign(b[i] - b[j])
    return s / (n * (n - 1) / 2)


def main():
    d, n, m = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    exact = np.load(os.path.join(d, "exact_signed.npy")).astype(np.float64).reshape(m, n, -1)
    imp_exact = np.abs(exact).sum(2).mean(0)
    rms_exact = np.sqrt((exact ** 2).mean())
    runs = []
    meta = {}
    for path in ("runs.json", os.path.join("shap", "shap.json")):
        p = os.path.join(d, path)
        if os.path.exists(p):
            for r in json.load(open(p))["runs"]:
                meta[os.path.join(os.path.dirname(p), r["file"])] = r
    if os.path.exists(os.path.join(d, "dasp.json")):
        j = json.load(open(os.path.join(d, "dasp.json")))
        # A probabilistic pass propagates a mean and a variance: about two decodes.
        meta[os.path.join(d, "dasp.npy")] = {"explainer": "DASP", "budget": None, "seed": None,
                                             "evaluations": 2 * j["probabilistic_passes"], "seconds": j["seconds"],
                                             "file": "dasp.npy"}
    for path, r in sorted(meta.items()):
        if r["explainer"] == "exact":
            est = np.load(path).astype(np.float64).reshape(m, n, -1)
            r["matches_exact"] = float(np.abs(est - exact).max() / np.abs(exact).max())
            runs.append(dict(r, method="shap Exact"))
            continue
        est = np.load(path).astype(np.float64).reshape(m, n, -1)
        imp = np.abs(est).sum(2).mean(0)
        runs.append(dict(r, method=r.get("method") or {"permutation": "shap Permutation", "kernel": "shap KernelSHAP",
                                                         "sampling": "shap Sampling", "DASP": "DASP"}[r["explainer"]],
                         phi_error=float(np.sqrt(((est - exact) ** 2).mean()) / rms_exact),
                         value_error=float(np.abs(imp - imp_exact).max() / imp_exact.max()),
                         same_order=bool((np.argsort(-imp, kind="stable") == np.argsort(-imp_exact, kind="stable")).all()),
                         kendall_tau=float(kendall(imp, imp_exact))))
    groups = {}
    for r in runs:
        if "phi_error" in r:
            groups.setdefault((r["method"], r["budget"]), []).append(r)
    rows = []
    for (method, budget), rs in sorted(groups.items(), key=lambda x: (x[0][0], x[0][1] or 0)):
        rows.append({"method": method, "budget": budget, "runs": len(rs),
                     "evaluations_per_vector": float(np.mean([r["evaluations"] for r in rs])) / m,
                     "seconds": float(np.mean([r["seconds"] for r in rs])),
                     "phi_error": float(np.mean([r["phi_error"] for r in rs])),
                     "value_error": float(np.mean([r["value_error"] for r in rs])),
                     "same_order": sum(r["same_order"] for r in rs), "kendall_tau": float(np.mean([r["kendall_tau"] for r in rs])),
                     "layers": rs[0].get("layers")})
    with open(os.path.join(d, "errors.json"), "w") as f:
        json.dump({"n": n, "m": m, "rows": rows, "runs": runs}, f, indent=1)
    with open(os.path.join(d, "errors.csv"), "w") as f:
        f.write("series,x,y\n")
        for r in rows:
            f.write(f"{r['method']},{r['evaluations_per_vector']:.1f},{r['phi_error']}\n")
    print(f"n = {n}, m = {m}")
    print("| method | evaluations per latent vector | seconds | phi error (relative RMS) | value error (max, relative) | "
          "same order | Kendall tau |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        label = r["method"] + (f" (L = {r['layers']})" if r.get("layers") is not None else "")
        print(f"| {label} | {r['evaluations_per_vector']:.0f} | {r['seconds']:.2f} | {100 * r['phi_error']:.2f} % | "
              f"{100 * r['value_error']:.2f} % | {r['same_order']}/{r['runs']} | {r['kendall_tau']:.3f} |")
    for r in runs:
        if r["method"] == "shap Exact":
            print(f"shap Exact against knitlatent exact: largest difference {100 * r['matches_exact']:.2e} % of the largest value")


if __name__ == "__main__":
    main()
