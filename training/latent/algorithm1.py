#!/usr/bin/python3
"""Algorithm 1 of Trunz et al. 2022 (Sec. 3.4) on an encoder-decoder, with the baselines it is judged
against: a convolutional autoencoder of knit-fabric crops (--task fabric, fabricae.py), or the
neural BTF of Rainer et al. 2019 on a BTF captured by knitrender (--task btf, neuralbtf.py).

  algorithm1.py --data KNITBENCH_SET --out DIR [--latent 32] [--epochs E] [--coverages 0.9,0.95,0.99]
                [--scratch-sizes 12,16] [--m 2000] [--epoch-crops N] [--val-photos V] [--seed S]
  algorithm1.py --task btf --data BTF.npy --out DIR [--pairs P] [--val-pairs Q] [--shapley-pairs S] ...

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

A task is the model and its data: new_net, epoch_batches and loss (training), val_mse, val_codes
and decode_mse (held-out errors), example_latents and export_decoder (the Shapley analysis),
prune and pruning_gap (step 6), strip (the reconstructions) and describe.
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
import neuralbtf  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def fmt(s):
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class FabricTask:
    """The fabric autoencoder on a knitbench set (fabricae.py)."""
    spec_keys = ("data", "latent", "epochs", "epoch_crops", "batch", "lr", "width", "val_photos", "seed", "threads")

    def __init__(self, a):
        self.a = a
        self.data = fabricae.FabricSet(a.data, a.val_photos)
        self.steps = a.epoch_crops // a.batch

    def describe(self):
        return {"train_photos": len(self.data.train), "val_crops": len(self.data.val)}

    def summary(self):
        return f"{len(self.data.train)} training photos, {len(self.data.val)} held-out crops of {self.a.val_photos} photos"

    def new_net(self, latent):
        return fabricae.FabricAE(latent, self.a.width)

    def epoch_batches(self, epoch):
        # The crops of an epoch depend on the epoch alone: every run sees the same data.
        a = self.a
        rng = np.random.default_rng([a.seed, epoch])
        x = self.data.random_crops(a.epoch_crops, rng)
        perm = torch.from_numpy(rng.permutation(len(x)))
        return [x[perm[s * a.batch:(s + 1) * a.batch]] for s in range(self.steps)]

    def loss(self, net, xb):
        return ((net(xb) - xb) ** 2).mean()

    def val_mse(self, net):
        return fabricae.mse(net, self.data.val)

    def val_codes(self, net):
        return fabricae.encode_all(net, self.data.val)

    def decode_mse(self, net, z):
        return fabricae.decode_mse(net, z, self.data.val)

    def example_latents(self, net):
        """The m latent codes of the Shapley analysis: codes of m training crops, the same crops
        for every network."""
        x = self.data.random_crops(self.a.m, np.random.default_rng([self.a.seed, 1 << 20]))
        return fabricae.encode_all(net, x).numpy().astype(np.float32)

    def export_decoder(self, net, path):
        fabricae.export_decoder(net, path)

    def prune(self, net, keep, opt_state):
        return fabricae.prune(net, keep, opt_state)

    def pruning_gap(self, full, small, keep):
        # At the moment of pruning the pruned network decodes what the full one decodes with the
        # other dimensions at 0 (the baseline of the analysis).
        with torch.no_grad():
            zf = fabricae.encode_all(full, self.data.val[:64])
            mask = torch.zeros(full.latent)
            mask[list(keep)] = 1
            return float((full.decode(zf * mask) - small(self.data.val[:64])).abs().max())

    def strip(self, path, net, values):
        return strip(path, net, values, self.data.val)

    def extra_report(self, rows, full_rec, full_net):
        return None


class Runner:
    def __init__(self, a, task):
        self.a, self.task = a, task
        self.out = a.out
        self.spec = {k: getattr(a, k) for k in task.spec_keys}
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
        steps = self.task.steps
        total = steps * a.epochs
        torch.manual_seed(a.seed)
        net = self.task.new_net(latent)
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
            net.train()
            loss_sum = 0.0
            for s, batch in enumerate(self.task.epoch_batches(epoch)):
                for g in opt.param_groups:
                    g["lr"] = self.lr_at(epoch * steps + s, total)
                loss = self.task.loss(net, batch)
                opt.zero_grad()
                loss.backward()
                opt.step()
                loss_sum += float(loss)
            epoch += 1
            val = self.task.val_mse(net)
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

    def analyse(self, net, stage):
        """Steps 2-4 for the network `net` at `stage` (half or end): values.json and curves.json."""
        a = self.a
        d = os.path.join(self.out, "analysis_" + stage)
        os.makedirs(d, exist_ok=True)
        values_path, curves_path = os.path.join(d, "values.json"), os.path.join(d, "curves.json")
        if os.path.exists(curves_path):
            return json.load(open(values_path)), json.load(open(curves_path))
        # Step 2: m latent codes of training crops.
        z = self.task.example_latents(net)
        fabricae.save_npy(os.path.join(d, "latents.npy"), z)
        self.task.export_decoder(net, os.path.join(d, "decoder.onnx"))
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
        zv = self.task.val_codes(net)
        n = zv.shape[1]

        def mse_keeping(order, h):
            mask = torch.zeros(n)
            mask[list(order[:h])] = 1
            return self.task.decode_mse(net, zv * mask)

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
            pca.append(self.task.decode_mse(net, torch.from_numpy(mean) + zc @ v.T @ v))
        curves["pca"] = pca
        curves["pca_explained_variance"] = ((sv ** 2).cumsum() / (sv ** 2).sum()).tolist()
        curves["cumulative"] = values["cumulative"]
        curves["val_examples"] = len(zv)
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
    ap.add_argument("--task", choices=("fabric", "btf"), default="fabric",
                    help="fabric: the autoencoder of knitbench photos; btf: the neural BTF of a knitrender --btf capture")
    ap.add_argument("--data", required=True, help="fabric: a knitbench generate set (DIR/case_*/photo.png); btf: BTF.npy")
    ap.add_argument("--out", required=True)
    ap.add_argument("--latent", type=int, default=32, help="initial latent size")
    ap.add_argument("--epochs", type=int, default=None, help="epochs of a full training (the analysis is at half; fabric 30, btf 20)")
    ap.add_argument("--epoch-crops", type=int, default=4096, help="fabric: random training crops per epoch")
    ap.add_argument("--batch", type=int, default=None, help="crops (fabric, 64) or texels (btf, 32) per step")
    ap.add_argument("--lr", type=float, default=None, help="Adam's learning rate (fabric 2e-3, btf 1e-3)")
    ap.add_argument("--width", type=int, default=None, help="channels of the first convolution (fabric, 16) or the decoder's width (btf, 128)")
    ap.add_argument("--val-photos", type=int, default=6, help="fabric: the last V photos of the set are held out")
    ap.add_argument("--pairs", type=int, default=512, help="btf: random light and view pairs per texel and step")
    ap.add_argument("--encoder-pairs", type=int, default=2048, help="btf: the pairs of each ABRDF the encoder reads (a fixed random subset)")
    ap.add_argument("--val-pairs", type=int, default=2048, help="btf: the pairs every error is measured at (all texels)")
    ap.add_argument("--variance", default=None, help="btf: the capture's variance (knitrender --btf --variance), for its noise floor")
    ap.add_argument("--shapley-pairs", type=int, default=200, help="btf: the pairs each example code is decoded at for the Shapley values")
    ap.add_argument("--m", type=int, default=None,
                    help="example latent codes of the Shapley analysis (fabric: 2000 crops, the seed's 2000; btf: 100 texels, the seed's 100)")
    ap.add_argument("--method", default="permutation", help="knitlatent shapley --method")
    ap.add_argument("--error", type=float, default=0.01, help="knitlatent shapley --error")
    ap.add_argument("--coverages", default=None, help="shares of the total contribution that choose k (fabric 0.9,0.95,0.99; btf 0.95,0.99)")
    ap.add_argument("--prune-sizes", default="", help="further sizes pruned to (and trained from scratch), beside the coverages'")
    ap.add_argument("--scratch-sizes", default="", help="further latent sizes trained from scratch (e.g. 12,16)")
    ap.add_argument("--random-orders", type=int, default=8)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--knitlatent", default=os.path.join(ROOT, "build", "tools", "knitlatent"))
    ap.add_argument("--quiet-shapley", action="store_true")
    a = ap.parse_args()
    defaults = {"fabric": {"epochs": 30, "batch": 64, "lr": 2e-3, "width": 16, "m": 2000, "coverages": "0.9,0.95,0.99"},
                "btf": {"epochs": 20, "batch": 32, "lr": 1e-3, "width": 128, "m": 100, "coverages": "0.95,0.99"}}[a.task]
    for k, v in defaults.items():
        if getattr(a, k) is None:
            setattr(a, k, v)
    a.coverages = [float(c) for c in a.coverages.split(",") if c]
    a.prune_sizes = [int(k) for k in a.prune_sizes.split(",") if k]
    if any(not 1 <= k <= a.latent for k in a.prune_sizes):
        raise SystemExit(f"--prune-sizes {a.prune_sizes}: expected sizes in 1..{a.latent}")
    if not a.coverages or any(not 0 < c <= 1 for c in a.coverages):
        raise SystemExit(f"--coverages {a.coverages}: expected shares in (0, 1]")
    if a.epochs < 2 or (a.task == "fabric" and a.epoch_crops < a.batch):
        raise SystemExit("--epochs must be at least 2 and --epoch-crops at least --batch")
    if min(a.pairs, a.encoder_pairs, a.val_pairs, a.shapley_pairs, a.m, a.batch) < 1:
        raise SystemExit("--pairs, --encoder-pairs, --val-pairs, --shapley-pairs, --m and --batch must be at least 1")
    if not os.access(a.knitlatent, os.X_OK):
        raise SystemExit(f"{a.knitlatent}: knitlatent not found (build the project, or pass --knitlatent)")
    torch.set_num_threads(a.threads)
    os.makedirs(a.out, exist_ok=True)
    task = FabricTask(a) if a.task == "fabric" else neuralbtf.BtfTask(a)
    log(f"data: {task.summary()}")
    run = Runner(a, task)
    half = a.epochs // 2

    # Steps 1-5: the full model to half-way, its analysis, the chosen k.
    half_path = os.path.join(a.out, "full_half.pt")
    if not os.path.exists(half_path):
        run.train("full", a.latent, stop=half)  # it continues to the end below
    ck = torch.load(half_path)
    half_net = task.new_net(a.latent)
    half_net.load_state_dict(ck["net"])
    t = time.time()
    values_half, curves_half = run.analyse(half_net, "half")
    shapley_seconds = values_half["seconds"]
    # A k that keeps every dimension is the full model itself (its row of the table).
    ks = sorted(k for k in {k_at(values_half, c) for c in a.coverages} | set(a.prune_sizes) if k < a.latent)
    log(f"half-way: k = {ks} at coverages {a.coverages} (Shapley values in {shapley_seconds:.1f} s, "
        f"analysis {time.time() - t:.1f} s)")
    strip_kept = task.strip(os.path.join(a.out, "strip.png"), half_net, values_half)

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
        net_k = task.new_net(k)
        net_k.load_state_dict(torch.load(os.path.join(a.out, f"scratch_k{k}.pt"))["net"])
        os.makedirs(dk, exist_ok=True)
        task.export_decoder(net_k, os.path.join(dk, "decoder.onnx"))
        fabricae.save_npy(os.path.join(dk, "latents.npy"), task.example_latents(net_k))

    for k in ks:
        keep = values_half["order"][:k]
        small, opt_state = task.prune(half_net, keep, ck["opt"])
        gap = task.pruning_gap(half_net, small, keep)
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
        "task": a.task, "data": os.path.abspath(a.data), **task.describe(),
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
    # The models as their consumer reads them (btf: knitrender's neural BTF), the full one and
    # each pruned one.
    if hasattr(task, "export_model"):
        task.export_model(full_net, os.path.join(a.out, f"model_k{a.latent}"))
        for r in rows:
            net_k = task.new_net(r["k"])
            net_k.load_state_dict(torch.load(os.path.join(a.out, f"pruned_k{r['k']}.pt"))["net"])
            task.export_model(net_k, os.path.join(a.out, f"model_k{r['k']}"))
    compression = task.extra_report(rows, full_rec, full_net)
    if compression is not None:
        report["compression"] = compression
    fabricae.save_json(os.path.join(a.out, "report.json"), report)
    md = ["| share covered (half-way) | k | MSE pruned (Algorithm 1) | MSE from scratch | pruned vs scratch | pruned vs full |",
          "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        md.append(f"| {100 * r['coverage']:.1f} % | {r['k']} | {r['pruned_mse']:.6f} | {r['scratch_mse']:.6f} | "
                  f"{100 * r['pruned_vs_scratch']:+.1f} % | {100 * r['pruned_vs_full']:+.1f} % |")
    md.append(f"| 100 % | {a.latent} (full) | {full_rec['val_mse']:.6f} | | | |")
    if report.get("noise_mse") is not None:
        md.append(f"\nThe capture's own noise: MSE {report['noise_mse']:.6f} (what the noise-free BTF would score).")
    if compression is not None:
        md += ["", "| k | MSE | floats stored (latents + decoder) | ratio to the raw BTF | PCA components at that MSE | ratio to PCA |",
               "| --- | --- | --- | --- | --- | --- |"]
        for r in compression["rows"]:
            md.append(f"| {r['k']} | {r['mse']:.6f} | {r['neural_floats']} | {r['ratio_raw']:.3g}x | {r['pca_components']} | "
                      f"{r['ratio_pca']:.3g}x |")
    with open(os.path.join(a.out, "report.md.tmp"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(a.out, "report.md.tmp"), os.path.join(a.out, "report.md"))
    log("\n".join(md))
    log(f"algorithm1: wrote {a.out}/report.json, report.md, curves.csv, strip.png")


if __name__ == "__main__":
    main()
