"""The `shap` package's explainers on an ONNX decoder with the baseline 0, at given evaluation
budgets per latent vector, for bench/latent-estimators.sh (runs in a virtual environment with
shap and onnxruntime from PyPI; the project itself does not use Python at run time).

  shap_compare.py DECODER.onnx LATENTS.npy --budgets 100,200,... --out DIR [--seeds 3] [--exact]

Writes DIR/shap_{explainer}_{budget}_{seed}.npy (signed values, shape (m * n, outputs), row
z * n + i, the layout of knitlatent --per-example) and DIR/shap.json with the decoder evaluations
each run made (counted in the model function) and its seconds. --exact also runs
shap.explainers.Exact (2^n coalitions), a cross-check of knitlatent's exact signed values.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort
import shap


class Decoder:
    def __init__(self, path):
        so = ort.SessionOptions()
        so.intra_op_num_threads = 2
        self.s = ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])
        self.name = self.s.get_inputs()[0].name
        self.evaluations = 0

    def __call__(self, z):
        z = np.asarray(z, dtype=np.float32)
        self.evaluations += len(z)
        out = []
        for a in range(0, len(z), 4096):
            out.append(self.s.run(None, {self.name: z[a:a + 4096]})[0])
        return np.concatenate(out)


def as_array(v, m, n):
    """(m, n, outputs) from whatever layout the explainer returned."""
    if isinstance(v, list):  # KernelExplainer: one (m, n) array per output
        v = np.stack(v, axis=-1)
    v = np.asarray(v)
    if v.shape[:2] != (m, n):
        raise SystemExit(f"unexpected shap output shape {v.shape}")
    return v.reshape(m * n, -1).astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("decoder")
    ap.add_argument("latents")
    ap.add_argument("--budgets", required=True, help="decoder evaluations per latent vector")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--explainers", default="permutation,kernel")
    ap.add_argument("--exact", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    z = np.load(a.latents).astype(np.float32)
    m, n = z.shape
    f = Decoder(a.decoder)
    background = np.zeros((1, n), dtype=np.float32)
    runs = []
    if a.exact:
        f.evaluations = 0
        t = time.time()
        ex = shap.explainers.Exact(f, shap.maskers.Independent(background, max_samples=1))
        v = ex(z).values
        np.save(os.path.join(a.out, "shap_exact.npy"), as_array(v, m, n))
        runs.append({"explainer": "exact", "budget": None, "seed": None, "evaluations": f.evaluations,
                     "seconds": time.time() - t, "file": "shap_exact.npy"})
        print(f"shap exact: {f.evaluations} evaluations, {time.time() - t:.1f} s", file=sys.stderr, flush=True)
    for budget in [int(b) for b in a.budgets.split(",")]:
        for seed in range(a.seeds):
            for kind in a.explainers.split(","):
                f.evaluations = 0
                t = time.time()
                np.random.seed(seed)
                if kind == "permutation":
                    # Antithetic permutations (forward and reverse); max_evals is per latent vector.
                    ex = shap.explainers.Permutation(f, shap.maskers.Independent(background, max_samples=1), seed=seed)
                    v = ex(z, max_evals=budget, silent=True).values
                elif kind == "kernel":
                    # KernelSHAP: paired coalition sampling and the Shapley-kernel weighted regression,
                    # without the package's default l1_reg="num_features(10)" (a LARS selection of 10
                    # features per output, which zeroes dimensions beyond 10 and runs per output).
                    ex = shap.KernelExplainer(f, background)
                    v = ex.shap_values(z, nsamples=budget, silent=True, l1_reg=False)
                elif kind == "sampling":
                    ex = shap.explainers.Sampling(f, background)
                    v = ex.shap_values(z, nsamples=budget, silent=True)
                else:
                    raise SystemExit(f"--explainers: unknown {kind}")
                name = f"shap_{kind}_{budget}_{seed}.npy"
                np.save(os.path.join(a.out, name), as_array(v, m, n))
                runs.append({"explainer": kind, "budget": budget, "seed": seed, "evaluations": f.evaluations,
                             "seconds": time.time() - t, "file": name})
                print(f"shap {kind} budget {budget} seed {seed}: {f.evaluations / m:.0f} evaluations per vector, "
                      f"{time.time() - t:.1f} s", file=sys.stderr, flush=True)
    with open(os.path.join(a.out, "shap.json"), "w") as fo:
        json.dump({"shap": shap.__version__, "onnxruntime": ort.__version__, "m": m, "n": n, "runs": runs}, fo, indent=1)


if __name__ == "__main__":
    main()
