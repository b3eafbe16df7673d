#!/usr/bin/python3
"""DASP (Ancona et al. 2019, "Explaining deep neural networks with a polynomial time algorithm
for Shapley values approximation") on a FabricAE decoder of training/latent, the seed's method
for its Shapley values (Trunz et al. 2022, Eqs. 3-4).

  dasp.py CHECKPOINT.pt LATENTS.npy -o PHI.npy [--json OUT.json]

For latent dimension i and coalition size k, the coalition is a random k-subset of the other
n - 1 dimensions: each other dimension j is present with probability p = k / (n - 1), so its
input is Gaussian with mean p z_j and variance p (1 - p) z_j^2 (baseline 0), as in DASP's
lightweight probabilistic network (Gast and Roth 2018). Means and variances are propagated
through the decoder's layers in float64: linear and transposed-convolution layers map means by
the layer and variances by the squared weights (independent inputs); ELU by the moments of a
rectified-exponential Gaussian (closed forms below). Then
  E_k[phi_ic] = E[d_c(z_{S+i})] - E[d_c(z_S)],   phi_ic = 1/n sum_k E_k[phi_ic]   (Eq. 3),
the signed values that SHAP estimates; the seed's Eq. 4 takes the absolute value of E_k per
component before the sum over k, which is written as `eq4_values` in the JSON.
The cost is 2 n^2 probabilistic passes (mean and variance: about twice a plain decode) per
latent vector.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "training", "latent"))
import fabricae  # noqa: E402

SQRT2 = math.sqrt(2.0)


def Phi(x):
    return 0.5 * (1 + torch.erf(x / SQRT2))


def phi(x):
    return torch.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)


def elu_moments(mu, var):
    """Mean and variance of ELU(X), X ~ N(mu, var):
    E[X; X > 0] = mu Phi(a) + s phi(a), a = mu / s
    E[e^X - 1; X < 0] = e^{mu + s^2/2} Phi(-(mu + s^2)/s) - Phi(-a)
    E[X^2; X > 0] = (mu^2 + s^2) Phi(a) + mu s phi(a)
    E[(e^X - 1)^2; X < 0] = e^{2 mu + 2 s^2} Phi(-(mu + 2 s^2)/s) - 2 e^{mu + s^2/2} Phi(-(mu + s^2)/s) + Phi(-a)."""
    s = torch.sqrt(var.clamp_min(1e-24))
    a = mu / s
    # exp(x) Phi(y) evaluated as exp(x + log Phi(y)) to stay finite where exp(x) is huge and Phi(y) tiny.
    def ephi(x, y):
        return torch.exp(x + torch.log(Phi(y).clamp_min(1e-300)))
    pos1 = mu * Phi(a) + s * phi(a)
    neg1 = ephi(mu + var / 2, -(mu + var) / s) - Phi(-a)
    pos2 = (mu * mu + var) * Phi(a) + mu * s * phi(a)
    neg2 = ephi(2 * mu + 2 * var, -(mu + 2 * var) / s) - 2 * ephi(mu + var / 2, -(mu + var) / s) + Phi(-a)
    m1 = pos1 + neg1
    m2 = pos2 + neg2
    return m1, (m2 - m1 * m1).clamp_min(0)


def propagate(net, mu, var):
    """Means and variances of the decoder's output for independent Gaussian latents."""
    lin = net.from_z
    w = lin.weight.double()
    mu = mu @ w.T + lin.bias.double()
    var = var @ (w * w).T
    c = 4 * net.width
    mu, var = mu.view(-1, c, 4, 4), var.view(-1, c, 4, 4)
    for layer in net.deconv:
        if isinstance(layer, torch.nn.ELU):
            mu, var = elu_moments(mu, var)
        else:  # ConvTranspose2d(k=4, s=2, p=1)
            w = layer.weight.double()
            mu = F.conv_transpose2d(mu, w, layer.bias.double(), stride=2, padding=1)
            var = F.conv_transpose2d(var, w * w, None, stride=2, padding=1)
    return mu.flatten(1), var.flatten(1)


def dasp(net, z):
    """Signed phi (m, n, outputs) and the seed's Eq. 4 values (n,)."""
    m, n = z.shape
    z = torch.from_numpy(z).double()
    out_phi, eq4 = [], torch.zeros(n, dtype=torch.float64)
    ks = torch.arange(n, dtype=torch.float64)
    p = ks / max(n - 1, 1)  # inclusion probability of each other dimension at size k
    eye = torch.eye(n, dtype=torch.float64)
    with torch.no_grad():
        for zk in z:
            # Rows (i, k): without i, then with i.
            others = (1 - eye)[:, None, :]                      # i, 1, j
            mu_wo = others * p[None, :, None] * zk[None, None, :]   # i, k, j
            var_wo = others * (p * (1 - p))[None, :, None] * (zk * zk)[None, None, :]
            mu_w = mu_wo + eye[:, None, :] * zk[None, None, :]
            mu_in = torch.cat([mu_wo.reshape(-1, n), mu_w.reshape(-1, n)])
            var_in = torch.cat([var_wo.reshape(-1, n), var_wo.reshape(-1, n)])
            mo, _ = propagate(net, mu_in, var_in)
            e_wo, e_w = mo[:n * n].view(n, n, -1), mo[n * n:].view(n, n, -1)
            diff = e_w - e_wo                                  # i, k, c: E_k[phi_ic]
            out_phi.append((diff.mean(1)).float())
            eq4 += diff.abs().sum(2).mean(1)                   # Eq. 4, summed over c, Eq. 3
    return torch.stack(out_phi).numpy(), (eq4 / m).numpy()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("latents")
    ap.add_argument("-o", "--output", required=True, help="signed phi as .npy, shape (m * n, outputs)")
    ap.add_argument("--json")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    ck = torch.load(a.checkpoint)
    latent = ck["net"]["to_z.weight"].shape[0]
    width = ck["net"]["conv.0.weight"].shape[0]
    net = fabricae.FabricAE(latent, width)
    net.load_state_dict(ck["net"])
    net.eval()
    z = np.load(a.latents).astype(np.float32)
    if z.ndim != 2 or z.shape[1] != latent:
        raise SystemExit(f"{a.latents}: expected (m, {latent}) latent vectors, got {z.shape}")
    t = time.time()
    phi_s, eq4 = dasp(net, z)
    seconds = time.time() - t
    m, n = z.shape
    np.save(a.output, phi_s.reshape(m * n, -1))
    values = np.abs(phi_s).sum(2).mean(0)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"n": n, "m": m, "values": values.tolist(), "eq4_values": eq4.tolist(), "seconds": seconds,
                       "probabilistic_passes": 2 * n * n * m}, f, indent=1)
    print(f"dasp: n = {n}, m = {m}: {2 * n * n * m} probabilistic passes in {seconds:.2f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
