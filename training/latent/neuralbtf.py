"""The neural BTF of Rainer et al. 2019 on a BTF captured by `knitrender --btf`, as a task of
Algorithm 1 (algorithm1.py --task btf).

Data: BTF.npy, shape (views, lights, ny, nx, 3) of values L_o / E, and BTF.npy.json beside it
(docs/btf-format.md). Each texel's apparent BRDF (its 22 801 light and view pairs x RGB for the
Bonn dome) is one example. As the seed did after Rainer et al. (Sec. 4.1 of the Shapley chapter),
values are log-transformed, y = log(1 + v), and the encoder's input is whitened: each of its
dimensions standardized by its mean and deviation over the texels.

Network: encoder linear (a fixed random subset of --encoder-pairs pairs x 3, whitened) -> 256 ->
128 (LeakyReLU 0.01), linear to the latent z;
decoder linear (z, light x, light y, view x, view y) -> 128, three LeakyReLU layers of 128, linear
to RGB in the log domain: the decoder is queried per direction pair, with the directions'
projections on the sample plane (Rainer et al. 2019). MSE loss in the log domain on a random
set of pairs per texel and step, an epoch passing over every texel's pairs once in expectation;
Adam. The latent baseline is 0 (Sec. 3.3): pruning keeps the
encoder rows and the decoder's first-layer columns of the kept dimensions (the direction columns
stay), so the pruned network decodes what the full one decodes with the others at 0.

Errors are measured on every texel at a fixed random set of pairs (--val-pairs), in the log
domain the network is trained in. The coalition function of the Shapley analysis is the decoder
at a fixed random set of pairs (--shapley-pairs): each example latent code is decoded at each of
them, the seed's "pairs of view and light directions for randomly chosen pixels".
"""
import json
import math
import os

import numpy as np
import torch
import torch.nn as nn

import fabricae

SLOPE = 0.01  # LeakyReLU


class BtfSet:
    def __init__(self, path, val_pairs, seed, variance=None, encoder_pairs=2048):
        desc_path = path + ".json"
        if not os.path.exists(desc_path):
            raise SystemExit(f"{desc_path}: missing (knitrender --btf writes it beside the array)")
        desc = json.load(open(desc_path))
        try:
            v = np.load(path)
        except (OSError, ValueError) as e:
            raise SystemExit(f"{path}: not a readable .npy ({e})")
        if v.ndim != 5 or v.shape[4] != 3:
            raise SystemExit(f"{path}: expected shape (views, lights, ny, nx, 3), got {v.shape}")
        V, L, ny, nx, _ = v.shape
        dirs = np.asarray(desc["directions"], dtype=np.float64)
        if len(dirs) != V or len(dirs) != L:
            raise SystemExit(f"{desc_path}: {len(dirs)} directions for {V} views and {L} lights")
        self.desc, self.views, self.lights, self.ny, self.nx = desc, V, L, ny, nx
        self.T, self.P = ny * nx, V * L
        y = np.log1p(np.maximum(v, 0)).astype(np.float32)
        # Texel-major ABRDFs: pair p = view * lights + light.
        self.y = torch.from_numpy(np.ascontiguousarray(y.transpose(2, 3, 0, 1, 4).reshape(self.T, self.P, 3)))
        vi, li = np.meshgrid(np.arange(V), np.arange(L), indexing="ij")
        self.coords = torch.from_numpy(np.concatenate([dirs[li.ravel()][:, :2], dirs[vi.ravel()][:, :2]], 1).astype(np.float32))
        rng = np.random.default_rng([seed, 3 << 20])
        self.val_pairs = torch.from_numpy(np.sort(rng.choice(self.P, size=min(val_pairs, self.P), replace=False)))
        # The encoder reads each ABRDF at a fixed random subset of the pairs, whitened.
        rng = np.random.default_rng([seed, 5 << 20])
        self.enc_pairs = torch.from_numpy(np.sort(rng.choice(self.P, size=min(encoder_pairs, self.P), replace=False)))
        flat = self.y[:, self.enc_pairs].reshape(self.T, -1)
        self.mean = flat.mean(0)
        self.std = flat.std(0, unbiased=False).clamp_min(1e-3)
        self.x = (flat - self.mean) / self.std
        # The capture's own noise in the log domain (var / (1 + v)^2, the delta method) at the
        # error pairs: the MSE a model that recovered the noise-free BTF would have against it.
        self.noise_mse = None
        if variance:
            try:
                var = np.load(variance)
            except (OSError, ValueError) as e:
                raise SystemExit(f"{variance}: not a readable .npy ({e})")
            if var.shape != v.shape:
                raise SystemExit(f"{variance}: shape {var.shape}, expected the BTF's {v.shape}")
            var = var.transpose(2, 3, 0, 1, 4).reshape(self.T, self.P, 3)[:, self.val_pairs.numpy()]
            lin = np.expm1(self.y[:, self.val_pairs].numpy())
            self.noise_mse = float((var / (1 + lin) ** 2).mean())

    def values_bytes(self):
        return self.T * self.P * 3 * 4


class NeuralBtf(nn.Module):
    def __init__(self, latent, inputs, width=128):
        super().__init__()
        self.latent, self.inputs, self.width = latent, inputs, width
        self.enc = nn.Sequential(nn.Linear(inputs, 256), nn.LeakyReLU(SLOPE), nn.Linear(256, 128), nn.LeakyReLU(SLOPE))
        self.to_z = nn.Linear(128, latent)
        self.dec_in = nn.Linear(latent + 4, width)
        self.dec = nn.Sequential(nn.LeakyReLU(SLOPE), nn.Linear(width, width), nn.LeakyReLU(SLOPE), nn.Linear(width, width),
                                 nn.LeakyReLU(SLOPE), nn.Linear(width, 3))

    def encode(self, x):
        return self.to_z(self.enc(x))

    def decode(self, z, coords):
        return self.dec(self.dec_in(torch.cat([z, coords], -1)))

    def decoder_parameters(self):
        return sum(p.numel() for n, p in self.named_parameters() if n.startswith("dec"))


def decode_pairs(net, z, coords, pairs):
    """z (B, n) decoded at the pairs (B, Q) or (Q,) of coords: (B, Q, 3)."""
    if pairs.dim() == 1:
        c = coords[pairs][None].expand(z.shape[0], -1, -1)
    else:
        c = coords[pairs]
    return net.decode(z[:, None, :].expand(-1, c.shape[1], -1), c)


def prune(net, keep, opt_state=None):
    """Algorithm 1, step 6: len(keep) latent dimensions; the encoder's last rows and the decoder's
    first-layer latent columns of `keep` (in that order), the direction columns, and the Adam
    moments sliced the same way."""
    n = net.latent
    keep_t = torch.tensor(list(keep), dtype=torch.long)
    cols = torch.cat([keep_t, torch.arange(n, n + 4)])
    axes = {"to_z.weight": (0, keep_t), "to_z.bias": (0, keep_t), "dec_in.weight": (1, cols)}
    return fabricae.sliced(net, NeuralBtf(len(keep), net.inputs, net.width), axes, opt_state)


class ShapleyDecoder(nn.Module):
    """The coalition function: [batch, n] latents -> [batch, Q * 3], decoded at Q fixed pairs."""

    def __init__(self, net, coords):
        super().__init__()
        self.net = net
        self.register_buffer("coords", coords)

    def forward(self, z):
        c = self.coords[None].expand(z.shape[0], -1, -1)
        return self.net.decode(z[:, None, :].expand(-1, c.shape[1], -1), c).flatten(1)


class QueryDecoder(nn.Module):
    """The decoder as the renderer queries it: [batch, n + 4] (the latent code, the light's and
    the view's projections on the sample plane) -> [batch, 3] RGB in the log domain."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, x):
        return self.net.dec(self.net.dec_in(x))


class BtfTask:
    """What algorithm1.py's Runner needs of a model and its data."""
    spec_keys = ("data", "latent", "epochs", "batch", "lr", "width", "pairs", "encoder_pairs", "val_pairs", "shapley_pairs",
                 "seed", "threads")

    def __init__(self, a):
        self.a = a
        self.data = BtfSet(a.data, a.val_pairs, a.seed, a.variance, a.encoder_pairs)
        # An epoch passes over the data once in expectation: P / pairs rounds over the texels.
        self.rounds = max(1, math.ceil(self.data.P / a.pairs))
        self.steps = self.rounds * max(1, math.ceil(self.data.T / a.batch))

    def describe(self):
        d = self.data
        return {"texels": d.T, "pairs": d.P, "views": d.views, "lights": d.lights, "val_pairs": len(d.val_pairs),
                "noise_mse": d.noise_mse,
                "capture": {k: d.desc.get(k) for k in ("scene", "pattern", "texels", "texel_mm", "spp", "direction_set")}}

    def summary(self):
        d = self.data
        noise = f", the capture's noise {d.noise_mse:.3g} (MSE, log domain)" if d.noise_mse is not None else ""
        return f"{d.T} texels x {d.P} pairs ({d.views} views x {d.lights} lights), errors at {len(d.val_pairs)} pairs{noise}"

    def new_net(self, latent):
        return NeuralBtf(latent, self.data.x.shape[1], self.a.width)

    def epoch_batches(self, epoch):
        """P / pairs rounds over the texels in batches, each texel at --pairs random pairs a round:
        the same for every run (drawn from the epoch's seed)."""
        a, d = self.a, self.data
        rng = np.random.default_rng([a.seed, epoch])
        for _ in range(self.rounds):
            perm = torch.from_numpy(rng.permutation(d.T))
            for s in range(0, d.T, a.batch):
                t = perm[s:s + a.batch]
                yield t, torch.from_numpy(rng.integers(0, d.P, size=(len(t), a.pairs)))

    def loss(self, net, batch):
        t, pairs = batch
        d = self.data
        pred = decode_pairs(net, net.encode(d.x[t]), d.coords, pairs)
        return ((pred - d.y[t[:, None], pairs]) ** 2).mean()

    def val_codes(self, net):
        net.eval()
        with torch.no_grad():
            return torch.cat([net.encode(self.data.x[s:s + 256]) for s in range(0, self.data.T, 256)])

    def decode_mse(self, net, z):
        d = self.data
        net.eval()
        total = 0.0
        with torch.no_grad():
            for s in range(0, d.T, 32):
                pred = decode_pairs(net, z[s:s + 32], d.coords, d.val_pairs)
                total += float(((pred - d.y[s:s + 32][:, d.val_pairs]) ** 2).sum())
        return total / (d.T * len(d.val_pairs) * 3)

    def val_mse(self, net):
        return self.decode_mse(net, self.val_codes(net))

    def example_latents(self, net):
        """The codes of --m texels (all of them when there are fewer), drawn with the seed."""
        d = self.data
        rng = np.random.default_rng([self.a.seed, 1 << 20])
        t = torch.from_numpy(np.sort(rng.choice(d.T, size=min(self.a.m, d.T), replace=False)))
        return self.val_codes(net)[t].numpy().astype(np.float32)

    def shapley_pairs(self):
        rng = np.random.default_rng([self.a.seed, 4 << 20])
        return torch.from_numpy(np.sort(rng.choice(self.data.P, size=min(self.a.shapley_pairs, self.data.P), replace=False)))

    def export_decoder(self, net, path):
        net.eval()
        model = ShapleyDecoder(net, self.data.coords[self.shapley_pairs()].clone())
        torch.onnx.export(model, torch.zeros(2, net.latent), path + ".tmp", opset_version=13, input_names=["z"],
                          output_names=["rgb"], dynamic_axes={"z": {0: "batch"}, "rgb": {0: "batch"}}, do_constant_folding=True)
        os.replace(path + ".tmp", path)

    def prune(self, net, keep, opt_state):
        return prune(net, keep, opt_state)

    def pruning_gap(self, full, small, keep):
        d = self.data
        t = torch.arange(min(16, d.T))
        pairs = d.val_pairs[:64]
        with torch.no_grad():
            mask = torch.zeros(full.latent)
            mask[list(keep)] = 1
            a = decode_pairs(full, full.encode(d.x[t]) * mask, d.coords, pairs)
            b = decode_pairs(small, small.encode(d.x[t]), d.coords, pairs)
        return float((a - b).abs().max())

    def strip(self, path, net, values):
        """The seed's Figs. 4-5: the tile at two light and view pairs (both from the top; light and
        view 45 degrees apart) as captured and with the first 1, 2, 4, ... dimensions of the Shapley
        order kept, in the linear domain."""
        from PIL import Image, ImageDraw
        d = self.data
        n = net.latent
        hs = sorted({min(n, 1 << i) for i in range(int(math.log2(n)) + 2)})
        dirs = np.asarray(d.desc["directions"])
        oblique_l = int(np.argmin(np.abs(np.degrees(np.arccos(dirs[:, 2])) - 45)))
        oblique_v = int(np.argmin(np.abs(np.degrees(np.arccos(dirs[:, 2])) - 45) + 10 * (np.arange(len(dirs)) == oblique_l)))
        pairs = torch.tensor([0, oblique_v * d.lights + oblique_l])
        z = self.val_codes(net)
        zoom = max(1, 96 // d.nx)  # tiles about 96 px wide: the caption fits above 8 of them
        tw, th, pad, band = d.nx * zoom, d.ny * zoom, 2, 14
        cols = len(hs) + 1
        img = np.full((band + 2 * (th + pad) + pad, cols * (tw + pad) + pad, 3), 255, np.uint8)
        scale = float(np.expm1(d.y[:, pairs].numpy()).mean()) or 1.0
        for r, p in enumerate(pairs):
            cells = [d.y[:, p]]
            for h in hs:
                mask = torch.zeros(n)
                mask[values["order"][:h]] = 1
                with torch.no_grad():
                    cells.append(net.decode(z * mask, d.coords[p][None].expand(d.T, -1)))
            for c, cell in enumerate(cells):
                lin = np.expm1(cell.numpy()).reshape(d.ny, d.nx, 3) * (0.18 / scale)
                a = (np.clip(lin / (1 + lin), 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
                y0, x0 = band + pad + r * (th + pad), pad + c * (tw + pad)
                img[y0:y0 + th, x0:x0 + tw] = a.repeat(zoom, 0).repeat(zoom, 1)
        im = Image.fromarray(img)
        ImageDraw.Draw(im).text((pad, 1), f"captured, then the first {', '.join(map(str, hs))} dimensions (Shapley order)",
                                fill=(0, 0, 0))
        im.save(path + ".tmp.png")
        os.replace(path + ".tmp.png", path)
        return hs

    def export_model(self, net, out):
        """A neural BTF as knitrender reads it (src/neural/neural_btf.h): decoder.onnx (a
        QueryDecoder), latents.npy (a code per texel, row-major from the tile's top row),
        btf.json (the tile, the texels, the transform) and check.json (queries and the values
        PyTorch gives them, for the C++ side's test)."""
        d = self.data
        os.makedirs(out, exist_ok=True)
        net.eval()
        path = os.path.join(out, "decoder.onnx")
        torch.onnx.export(QueryDecoder(net), torch.zeros(2, net.latent + 4), path + ".tmp", opset_version=13,
                          input_names=["query"], output_names=["log_rgb"],
                          dynamic_axes={"query": {0: "batch"}, "log_rgb": {0: "batch"}}, do_constant_folding=True)
        os.replace(path + ".tmp", path)
        z = self.val_codes(net)
        fabricae.save_npy(os.path.join(out, "latents.npy"), z.numpy().astype(np.float32))
        desc = {"format": "knit-neural-btf-1", "latent": net.latent, "texels": [d.nx, d.ny],
                "texel_mm": d.desc.get("texel_mm"), "tile_stitches": d.desc.get("tile_stitches"),
                "value": "expm1 of the decoder's output: L_o / E as the capture stores it",
                "query": "latent code, light x, light y, view x, view y (unit directions toward the light and the viewer)",
                "capture": {k: d.desc.get(k) for k in ("scene", "pattern", "spp", "direction_set", "spec_hash")}}
        fabricae.save_json(os.path.join(out, "btf.json"), desc)
        rng = np.random.default_rng([self.a.seed, 6 << 20])
        texels = rng.integers(0, d.T, size=32)
        dirs = rng.normal(size=(32, 2, 3))
        dirs[:, :, 2] = np.abs(dirs[:, :, 2]) + 0.2
        dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
        x = torch.cat([z[texels], torch.from_numpy(dirs[:, :, :2].reshape(32, 4).astype(np.float32))], 1)
        with torch.no_grad():
            rgb = torch.expm1(QueryDecoder(net)(x)).clamp_min(0).numpy()
        fabricae.save_json(os.path.join(out, "check.json"), [
            {"texel": int(t), "light": dirs[i, 0].tolist(), "view": dirs[i, 1].tolist(), "rgb": rgb[i].tolist()}
            for i, t in enumerate(texels)])

    def extra_report(self, rows, full_rec, full_net):
        """Compression against the raw BTF and against PCA of the log ABRDF matrix (texels x
        pairs*3, UBO2014's representation) at the same held-out error: per row, the fewest
        principal components whose error is at most the pruned model's."""
        d = self.data
        flat = d.y.reshape(d.T, -1).double()
        mean = flat.mean(0)
        u, s, vt = torch.linalg.svd(flat - mean, full_matrices=False)
        cols = (d.val_pairs[:, None] * 3 + torch.arange(3)[None]).reshape(-1)
        target = flat[:, cols]
        pca = []
        for c in range(len(s) + 1):
            rec = mean[cols] + (u[:, :c] * s[:c]) @ vt[:c][:, cols]
            pca.append(float(((rec - target) ** 2).mean()))
        raw = d.T * d.P * 3
        dec = full_net.decoder_parameters()
        out = {"raw_floats": raw, "pca_mse": pca, "pca_floats_per_component": d.T + d.P * 3, "rows": []}
        for r in rows + [{"k": full_net.latent, "pruned_mse": full_rec["val_mse"]}]:
            k = r["k"]
            c = next((i for i, e in enumerate(pca) if e <= r["pruned_mse"]), len(pca) - 1)
            neural = d.T * k + dec - (full_net.latent - k) * full_net.width
            pca_floats = c * (d.T + d.P * 3) + d.P * 3
            out["rows"].append({"k": k, "mse": r["pruned_mse"], "neural_floats": neural, "pca_components": c,
                                "pca_floats": pca_floats, "ratio_raw": raw / neural, "ratio_pca": pca_floats / neural})
        return out
