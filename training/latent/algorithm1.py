#!/usr/bin/python3
"""Algorithm 1 of Trunz et al. 2022 (Sec. 3.4) on a convolutional autoencoder of knit-fabric crops,
with the baselines it is judged against.

  algorithm1.py --data KNITBENCH_SET --out DIR [--latent 32] [--epochs E] [--coverages 0.9,0.95,0.99]
                [--scratch-sizes 12,16] [--m 2000] [--epoch-crops N] [--val-photos V] [--seed S]

1. The full model (--latent dimensions) is trained for E/2 epochs (`full`, snapshot `full_half.pt`).
2. m latent codes of training crops are drawn; the decoder is exported to ONNX and
   `knitlatent shapley` orders the dimensions (permutation sampling until every standard error
   is below --error of the largest value).
3.-4. The order, its cumulative contribution and the held-out MSE against the number of kept
   dimensions are written for the Shapley order, random orders and PCA of the latent codes
   (the seed's Figs. 2-3, 9-10 and 13), in analysis_half/.
5. k is chosen at each --coverages share (the rows of the seed's Table 2).
6.-7. For each k the half-way network is pruned to the first k dimensions of the order (encoder
   rows, decoder columns and their Adam moments) and trained for the remaining E/2 epochs
   (`pruned_k{k}`), on the same crops and learning-rate schedule the full model sees.
The full model also finishes its E epochs and is analysed again (analysis_end/), and for every k
(and --scratch-sizes) a model is trained from scratch for E epochs (`scratch_k{k}`): the costly
baseline Algorithm 1 avoids. report.json and report.md hold the table, curves.csv the curves,
strip.png the reconstructions with the first 1, 2, 4, ... dimensions.

Every run checkpoints each epoch and every step's output is kept, so a stopped run resumes where
it stopped. Deterministic for a given seed and thread count.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fabricae  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def fmt(s):
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Runner:
    def __init__(self, a, data):
        self.a, self.data = a, data
        self.out = a.out
        self.spec = {k: getattr(a, k) for k in ("data", "latent", "epochs", "epoch_crops", "batch", "lr", "width",
                                                 "val_photos", "seed", "threads")}
        self.spec["data"] = os.path.abspath(self.spec["data"])

    def lr_at(self, step, total):
        # Adam with a cosine decay over the full training, the same schedule for every run, so a
        # pruned run resumed half-way continues the full model's schedule (Algorithm 1, step 7).
        return self.a.lr * 0.5 * (1 + math.cos(math.pi * min(step, total) / total))

    def train(self, name, latent, first_epoch=0, init=None, stop=None):
        """Trains run `name` up to epoch `stop` (default --epochs) of the --epochs schedule;
        `init` = (state_dict, opt_state) starts it at `first_epoch` from a pruned network.
        Returns the network, its optimizer and its record."""
        a = self.a
        stop = a.epochs if stop is None else stop
        path = os.path.join(self.out, name + ".pt")
        steps = a.epoch_crops // a.batch
        total = steps * a.epochs
        torch.manual_seed(a.seed)
        net = fabricae.FabricAE(latent, a.width)
        opt = torch.optim.Adam(net.parameters(), lr=a.lr)
        record = {"name": name, "latent": latent, "first_epoch": first_epoch, "history": [], "seconds": 0.0}
        epoch = first_epoch
        spec = dict(self.spec, latent=latent, first_epoch=first_epoch)
        if os.path.exists(path):
            ck = torch.load(path)
            if ck["spec"] != spec:
                raise SystemExit(f"{path}: a checkpoint of another run (remove {self.out} or choose another --out)")
            net.load_state_dict(ck["net"])
            opt.load_state_dict(ck["opt"])
            record, epoch = ck["record"], ck["epoch"]
            if epoch < stop:
                log(f"{name}: resumed after epoch {epoch}")
        elif init is not None:
            net.load_state_dict(init[0])
            opt.load_state_dict(init[1])
        t0 = time.time() - record["seconds"]
        started, start_epoch = time.time(), epoch
        while epoch < stop:
            # The crops of an epoch depend on the epoch alone: every run sees the same data.
            rng = np.random.default_rng([a.seed, epoch])
            x = self.data.random_crops(a.epoch_crops, rng)
            perm = torch.from_numpy(rng.permutation(len(x)))
            net.train()
            loss_sum = 0.0
            for s in range(steps):
                for g in opt.param_groups:
                    g["lr"] = self.lr_at(epoch * steps + s, total)
                xb = x[perm[s * a.batch:(s + 1) * a.batch]]
                loss = ((net(xb) - xb) ** 2).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                loss_sum += float(loss)
            epoch += 1
            val = fabricae.mse(net, self.data.val)
            record["history"].append({"epoch": epoch, "train_mse": loss_sum / steps, "val_mse": val})
            record["seconds"] = time.time() - t0
            self.save(path, net, opt, record, epoch, spec)
            if epoch == a.epochs // 2 and name == "full":
                self.save(os.path.join(self.out, "full_half.pt"), net, opt, record, epoch, spec)
            eta = (time.time() - started) / (epoch - start_epoch) * (stop - epoch)
            log(f"{name}: epoch {epoch}/{a.epochs} train MSE {loss_sum / steps:.5f} val MSE {val:.5f} "
                f"(elapsed {fmt(time.time() - started)}, eta {fmt(eta)})")
        record["val_mse"] = record["history"][-1]["val_mse"]
        return net, opt, record

    @staticmethod
    def save(path, net, opt, record, epoch, spec):
        torch.save({"spec": spec, "net": net.state_dict(), "opt": opt.state_dict(), "record": record, "epoch": epoch},
                   path + ".tmp")
        os.replace(path + ".tmp", path)

    def example_latents(self, net):
        """The m latent codes of the Shapley analysis: codes of m training crops, the same crops
        for every network."""
        x = self.data.random_crops(self.a.m, np.random.default_rng([self.a.seed, 1 << 20]))
        return fabricae.encode_all(net, x).numpy().astype(np.float32)

    def analyse(self, net, stage):
        """Steps 2-4 for the network `net` at `stage` (half or end): values.json and curves.json."""
        a = self.a
        d = os.path.join(self.out, "analysis_" + stage)
        os.makedirs(d, exist_ok=True)
        values_path, curves_path = os.path.join(d, "values.json"), os.path.join(d, "curves.json")
        if os.path.exists(curves_path):
            return json.load(open(values_path)), json.load(open(curves_path))
        # Step 2: m latent codes of training crops.
        z = self.example_latents(net)
        fabricae.save_npy(os.path.join(d, "latents.npy"), z)
        fabricae.export_decoder(net, os.path.join(d, "decoder.onnx"))
        # Step 3: the Shapley values through the ONNX Runtime C API.
        cmd = [a.knitlatent, "shapley", os.path.join(d, "decoder.onnx"), os.path.join(d, "latents.npy"),
               "--method", a.method, "--error", str(a.error), "--seed", str(a.seed), "--coverage", str(a.coverages[1 if len(a.coverages) > 1 else 0]),
               "--threads", str(a.threads), "-o", values_path, "--chart", os.path.join(d, "cumulative.png")]
        if a.quiet_shapley:
            cmd.append("-q")
        if not os.path.exists(values_path):  # a run stopped after the values resumes with the curves
            log(f"{stage}: " + " ".join(cmd))
            subprocess.run(cmd, check=True)
        values = json.load(open(values_path))
        # Step 4: the held-out MSE with the first h dimensions of each order kept, the others at
        # the baseline 0; and with the latent codes reconstructed from p principal components.
        xv = self.data.val
        zv = fabricae.encode_all(net, xv)
        n = zv.shape[1]

        def mse_keeping(order, h):
            mask = torch.zeros(n)
            mask[list(order[:h])] = 1
            return fabricae.decode_mse(net, zv * mask, xv)

        shap_order = values["order"]
        curves = {"kept": list(range(n + 1)), "shapley": [mse_keeping(shap_order, h) for h in range(n + 1)]}
        rng = np.random.default_rng([a.seed, 2 << 20])
        randoms = [rng.permutation(n).tolist() for _ in range(a.random_orders)]
        rand = np.array([[mse_keeping(o, h) for h in range(n + 1)] for o in randoms])
        curves["random_mean"], curves["random_min"], curves["random_max"] = (rand.mean(0).tolist(), rand.min(0).tolist(),
                                                                            rand.max(0).tolist())
        mean = z.mean(0)
        _, sv, vt = np.linalg.svd(z - mean, full_matrices=False)
        pca = []
        for p in range(n + 1):
            v = torch.from_numpy(vt[:p].astype(np.float32))
            zc = zv - torch.from_numpy(mean)
            pca.append(fabricae.decode_mse(net, torch.from_numpy(mean) + zc @ v.T @ v, xv))
        curves["pca"] = pca
        curves["pca_explained_variance"] = ((sv ** 2).cumsum() / (sv ** 2).sum()).tolist()
        curves["cumulative"] = values["cumulative"]
        curves["val_crops"] = len(xv)
        fabricae.save_json(curves_path, curves)
        return values, curves


def k_at(values, share):
    """The smallest k whose first k dimensions of the order cover `share` (knitlatent's rule)."""
    for i, c in enumerate(values["cumulative"]):
        if c >= share - 1e-12:
            return i + 1
    return len(values["cumulative"])


def strip(path, net, values, xv, count=4):
    """The seed's Fig. 11: held-out crops and their reconstructions with the first 1, 2, 4, ...
    dimensions kept, in the Shapley order (top block) and a random order (bottom block)."""
    from PIL import Image, ImageDraw
    n = net.latent
    hs = sorted({min(n, 1 << i) for i in range(int(math.log2(n)) + 2)})
    idx = np.linspace(0, len(xv) - 1, count).astype(int)
    x = xv[idx]
    z = fabricae.encode_all(net, x)
    rnd = np.random.default_rng(7).permutation(n).tolist()
    pad, s, band = 2, 3, 16  # px between tiles, magnification of a 32 px crop, label band
    tile = fabricae.CROP * s
    cols = len(hs) + 1
    width = cols * (tile + pad) + pad
    height = 2 * (band + count * (tile + pad)) + pad
    img = np.full((height, width, 3), 255, np.uint8)
    labels = []
    for block, (order, title) in enumerate(((values["order"], "Shapley order"), (rnd, "random order"))):
        top = block * (band + count * (tile + pad)) + band
        labels.append((top - band + 2, title))
        for r in range(count):
            y0 = top + pad + r * (tile + pad)
            cells = [x[r]]
            for h in hs:
                mask = torch.zeros(n)
                mask[order[:h]] = 1
                with torch.no_grad():
                    cells.append(net.decode((z[r] * mask)[None])[0])
            for c, t in enumerate(cells):
                a = (t.clamp(0, 1).permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)
                x0 = pad + c * (tile + pad)
                img[y0:y0 + tile, x0:x0 + tile] = a.repeat(s, 0).repeat(s, 1)
    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    for y, title in labels:
        draw.text((pad, y), f"{title}: input, then the first {', '.join(map(str, hs))} dimensions kept", fill=(0, 0, 0))
    im.save(path + ".tmp.png")
    os.replace(path + ".tmp.png", path)
    return hs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True, help="a knitbench generate set (DIR/case_*/photo.png)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--latent", type=int, default=32, help="initial latent size")
    ap.add_argument("--epochs", type=int, default=30, help="epochs of a full training (the analysis is at half)")
    ap.add_argument("--epoch-crops", type=int, default=4096, help="random training crops per epoch")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--width", type=int, default=16, help="channels of the first convolution")
    ap.add_argument("--val-photos", type=int, default=6, help="the last V photos of the set are held out")
    ap.add_argument("--m", type=int, default=2000, help="example latent codes of the Shapley analysis (the seed's 2000)")
    ap.add_argument("--method", default="permutation", help="knitlatent shapley --method")
    ap.add_argument("--error", type=float, default=0.01, help="knitlatent shapley --error")
    ap.add_argument("--coverages", default="0.9,0.95,0.99", help="shares of the total contribution that choose k")
    ap.add_argument("--prune-sizes", default="", help="further sizes pruned to (and trained from scratch), beside the coverages'")
    ap.add_argument("--scratch-sizes", default="", help="further latent sizes trained from scratch (e.g. 12,16)")
    ap.add_argument("--random-orders", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--knitlatent", default=os.path.join(ROOT, "build", "tools", "knitlatent"))
    ap.add_argument("--quiet-shapley", action="store_true")
    a = ap.parse_args()
    a.coverages = [float(c) for c in a.coverages.split(",") if c]
    a.prune_sizes = [int(k) for k in a.prune_sizes.split(",") if k]
    if any(not 1 <= k <= a.latent for k in a.prune_sizes):
        raise SystemExit(f"--prune-sizes {a.prune_sizes}: expected sizes in 1..{a.latent}")
    if not a.coverages or any(not 0 < c <= 1 for c in a.coverages):
        raise SystemExit(f"--coverages {a.coverages}: expected shares in (0, 1]")
    if a.epochs < 2 or a.epoch_crops < a.batch:
        raise SystemExit("--epochs must be at least 2 and --epoch-crops at least --batch")
    if not os.access(a.knitlatent, os.X_OK):
        raise SystemExit(f"{a.knitlatent}: knitlatent not found (build the project, or pass --knitlatent)")
    torch.set_num_threads(a.threads)
    os.makedirs(a.out, exist_ok=True)
    data = fabricae.FabricSet(a.data, a.val_photos)
    log(f"data: {len(data.train)} training photos, {len(data.val)} held-out crops of {a.val_photos} photos")
    run = Runner(a, data)
    half = a.epochs // 2

    # Steps 1-5: the full model to half-way, its analysis, the chosen k.
    half_path = os.path.join(a.out, "full_half.pt")
    if not os.path.exists(half_path):
        run.train("full", a.latent, stop=half)  # it continues to the end below
    ck = torch.load(half_path)
    half_net = fabricae.FabricAE(a.latent, a.width)
    half_net.load_state_dict(ck["net"])
    t = time.time()
    values_half, curves_half = run.analyse(half_net, "half")
    shapley_seconds = values_half["seconds"]
    # A k that keeps every dimension is the full model itself (its row of the table).
    ks = sorted(k for k in {k_at(values_half, c) for c in a.coverages} | set(a.prune_sizes) if k < a.latent)
    log(f"half-way: k = {ks} at coverages {a.coverages} (Shapley values in {shapley_seconds:.1f} s, "
        f"analysis {time.time() - t:.1f} s)")
    strip_kept = strip(os.path.join(a.out, "strip.png"), half_net, values_half, data.val)

    # The full model to the end, and its analysis.
    full_net, _, full_rec = run.train("full", a.latent)
    values_end, curves_end = run.analyse(full_net, "end")

    # Steps 6-7: pruned at each k and resumed; the same sizes trained from scratch.
    rows = []
    extra = [int(s) for s in a.scratch_sizes.split(",") if s]

    def export_scratch(k):
        """A from-scratch model's decoder and m latent codes, for the estimators' benchmark."""
        dk = os.path.join(a.out, f"scratch_k{k}_decoder")
        if os.path.exists(os.path.join(dk, "latents.npy")):
            return
        net_k = fabricae.FabricAE(k, a.width)
        net_k.load_state_dict(torch.load(os.path.join(a.out, f"scratch_k{k}.pt"))["net"])
        os.makedirs(dk, exist_ok=True)
        fabricae.export_decoder(net_k, os.path.join(dk, "decoder.onnx"))
        fabricae.save_npy(os.path.join(dk, "latents.npy"), run.example_latents(net_k))

    for k in ks:
        keep = values_half["order"][:k]
        small, opt_state = fabricae.prune(half_net, keep, ck["opt"])
        # At the moment of pruning the pruned network decodes what the full one decodes with the
        # other dimensions at 0 (the baseline of the analysis).
        with torch.no_grad():
            zf = fabricae.encode_all(half_net, data.val[:64])
            mask = torch.zeros(a.latent)
            mask[keep] = 1
            gap = float((half_net.decode(zf * mask) - small(data.val[:64])).abs().max())
        _, _, prec = run.train(f"pruned_k{k}", k, first_epoch=half, init=(small.state_dict(), opt_state))
        _, _, srec = run.train(f"scratch_k{k}", k)
        export_scratch(k)
        cov = values_half["cumulative"][k - 1]
        rows.append({"k": k, "coverage": cov, "pruned_mse": prec["val_mse"], "scratch_mse": srec["val_mse"],
                     "pruned_vs_scratch": prec["val_mse"] / srec["val_mse"] - 1,
                     "pruned_vs_full": prec["val_mse"] / full_rec["val_mse"] - 1,
                     "pruning_gap": gap, "pruned_seconds": prec["seconds"], "scratch_seconds": srec["seconds"]})
    scratch_extra = {}
    for k in extra:
        if k in ks:
            continue
        _, _, srec = run.train(f"scratch_k{k}", k)
        scratch_extra[k] = srec["val_mse"]
        export_scratch(k)

    # Curves for the charts (series, x, y).
    lines = ["series,x,y"]
    for stage, values, curves in (("half", values_half, curves_half), ("end", values_end, curves_end)):
        for i, c in enumerate(values["cumulative"]):
            lines.append(f"cumulative {stage},{i + 1},{c}")
        for key, label in (("shapley", "Shapley order"), ("random_mean", "random order (mean)"), ("pca", "PCA of the codes")):
            for h, v in enumerate(curves[key]):
                lines.append(f"{label} {stage},{h},{v}")
    with open(os.path.join(a.out, "curves.csv.tmp"), "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(os.path.join(a.out, "curves.csv.tmp"), os.path.join(a.out, "curves.csv"))

    report = {
        "data": os.path.abspath(a.data), "train_photos": len(data.train), "val_crops": len(data.val),
        "latent": a.latent, "epochs": a.epochs, "epoch_crops": a.epoch_crops, "seed": a.seed,
        "full_mse": full_rec["val_mse"], "full_seconds": full_rec["seconds"],
        "half": {"k": {str(c): k_at(values_half, c) for c in a.coverages}, "order": values_half["order"],
                 "values": values_half["values"], "standard_errors": values_half["standard_errors"],
                 "evaluations": values_half["evaluations"], "shapley_seconds": values_half["seconds"]},
        "end": {"k": {str(c): k_at(values_end, c) for c in a.coverages}, "order": values_end["order"],
                "values": values_end["values"], "standard_errors": values_end["standard_errors"],
                "evaluations": values_end["evaluations"], "shapley_seconds": values_end["seconds"]},
        "rows": rows, "scratch_extra": {str(k): v for k, v in scratch_extra.items()},
        "strip_kept": strip_kept,
    }
    fabricae.save_json(os.path.join(a.out, "report.json"), report)
    md = ["| share covered (half-way) | k | MSE pruned (Algorithm 1) | MSE from scratch | pruned vs scratch | pruned vs full |",
          "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        md.append(f"| {100 * r['coverage']:.1f} % | {r['k']} | {r['pruned_mse']:.6f} | {r['scratch_mse']:.6f} | "
                  f"{100 * r['pruned_vs_scratch']:+.1f} % | {100 * r['pruned_vs_full']:+.1f} % |")
    md.append(f"| 100 % | {a.latent} (full) | {full_rec['val_mse']:.6f} | | | |")
    with open(os.path.join(a.out, "report.md.tmp"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out, "report.md.tmp"), os.path.join(a.out, "report.md"))
    log("\n".join(md))
    log(f"algorithm1: wrote {a.out}/report.json, report.md, curves.csv, strip.png")


if __name__ == "__main__":
    main()
