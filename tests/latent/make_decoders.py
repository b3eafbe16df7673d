#!/usr/bin/python3
"""Decoders for knitlatent's tests, exported to ONNX with Debian's python3-onnx and numpy.

  make_decoders.py OUTDIR [--bench]

linear_*.onnx: d(z) = U diag(sigma) z + b with orthonormal U (Theorem 1 of Trunz et al. 2022:
the dimensions are the right singular vectors, so their Shapley order must be the order of
sigma), with distinct, close (1 % apart) and repeated singular values; their latents are
+-1 (Rademacher), so every dimension's |z_i| is the same and the order is sigma's exactly.
mlp.onnx: a nonlinear decoder (two tanh layers, random weights) for the estimators' accuracy,
with Gaussian latents. --bench adds mlp12 and mlp16 (n = 12 and 16, 64 hidden units and outputs) and
mlp32 (n = 32, m = 2000 latents: the seed's set-up; 128 hidden units, 256 outputs) for
bench/latent-shapley.sh. Every model has a dynamic batch; *.json holds sigma and reference
outputs computed here with numpy for the first latents.
"""
import json
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper


def save(path, nodes, inits, n, outputs):
    graph = helper.make_graph(
        nodes, os.path.basename(path),
        [helper.make_tensor_value_info("z", TensorProto.FLOAT, ["batch", n])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["batch", outputs])],
        [numpy_helper.from_array(a.astype(np.float32), name) for name, a in inits.items()])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, path)


def linear(out, name, sigma, outputs, rng, m=64):
    n = len(sigma)
    u, _ = np.linalg.qr(rng.standard_normal((outputs, n)))
    w = u * np.asarray(sigma)[None, :]           # outputs x n: U diag(sigma)
    b = rng.standard_normal(outputs) * 0.1
    save(os.path.join(out, name + ".onnx"), [helper.make_node("Gemm", ["z", "W", "b"], ["y"], transB=1)],
         {"W": w, "b": b}, n, outputs)
    z = rng.choice([-1.0, 1.0], size=(m, n)).astype(np.float32)
    np.save(os.path.join(out, name + ".npy"), z)
    ref = (z[:4].astype(np.float64) @ w.T + b).tolist()
    with open(os.path.join(out, name + ".json"), "w") as f:
        json.dump({"sigma": list(map(float, sigma)), "outputs": outputs, "reference": ref}, f)


def mlp(out, rng, n=10, hidden=24, outputs=16, m=24, name="mlp"):
    w1 = rng.standard_normal((hidden, n)) * 0.8
    b1 = rng.standard_normal(hidden) * 0.3
    w2 = rng.standard_normal((outputs, hidden)) * 0.6
    b2 = rng.standard_normal(outputs) * 0.1
    nodes = [helper.make_node("Gemm", ["z", "W1", "b1"], ["h"], transB=1), helper.make_node("Tanh", ["h"], ["t"]),
             helper.make_node("Gemm", ["t", "W2", "b2"], ["u"], transB=1), helper.make_node("Tanh", ["u"], ["y"])]
    save(os.path.join(out, name + ".onnx"), nodes, {"W1": w1, "b1": b1, "W2": w2, "b2": b2}, n, outputs)
    z = rng.standard_normal((m, n)).astype(np.float32)
    np.save(os.path.join(out, name + ".npy"), z)
    ref = np.tanh(np.tanh(z[:4].astype(np.float64) @ w1.T + b1) @ w2.T + b2).tolist()
    with open(os.path.join(out, name + ".json"), "w") as f:
        json.dump({"outputs": outputs, "reference": ref}, f)


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(20221)
    linear(out, "linear_distinct", [3.0, 0.4, 2.2, 1.5, 0.9, 2.7, 0.1, 1.1], 24, rng)
    linear(out, "linear_close", [1.00, 1.01, 1.02, 0.99, 1.03, 0.98, 1.04, 0.97], 20, rng)
    linear(out, "linear_repeated", [2.0, 1.0, 2.0, 0.5, 1.0, 3.0], 12, rng)
    mlp(out, rng)
    if "--bench" in sys.argv[2:]:
        mlp(out, np.random.default_rng(12), n=12, hidden=64, outputs=64, m=200, name="mlp12")
        mlp(out, np.random.default_rng(16), n=16, hidden=64, outputs=64, m=100, name="mlp16")
        mlp(out, np.random.default_rng(32), n=32, hidden=128, outputs=256, m=2000, name="mlp32")


if __name__ == "__main__":
    main()
