#!/usr/bin/python3
"""Trains one network of Sec. 5.5 on a dataset written by `knityarn dataset` and exports it to ONNX.

  train.py --data DIR --kind reg|reg_latent|reg_ae|reg_latent_ae|param|flyaway [--param KEY] --out MODELS
           [--name NAME] [--epochs E] [--batch B] [--lr LR] [--width W] [--limit N] [--seed S]

Reg (Eq. 5.10): L1 on the labels (Table 5.B.1 interval -> [0, 1]) plus cross-entropy on the ply
count. Reg_latent adds lambda_latent * L_latent (Eq. 5.12): the squared distance of the synthetic
latent codes to sg(mu_SMA), the mean latent code of the unlabelled "real" images over the last 5
batches. Reg^ae adds lambda_recon * L_recon (Eq. 5.11) on synthetic and real batches, interleaved;
Reg_latent^ae adds both.
The "real" images are the curve-reference renders of the `unlabeled` split.

Each epoch ends with the validation L1 (centered crops, the synthetic `val` split); the epoch with
the lowest one is kept (as the seed chose its best epoch on validation) and exported. A
checkpoint after every epoch lets an interrupted run resume where it stopped. Deterministic for
a given seed and thread count.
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

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import yarnnet  # noqa: E402


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def fmt(s):
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def evaluate(net, data, cols, ply, crop, batch=32):
    """Mean L1 per label (normalized units) and the ply-count accuracy on centered crops."""
    net.eval()
    errs, hits = [], 0
    with torch.no_grad():
        for s in range(0, len(data), batch):
            idx = list(range(s, min(len(data), s + batch)))
            out = net(data.batch(idx, crop))
            errs.append((out[:, :len(cols)] - data.y[idx][:, cols]).abs())
            if ply:
                hits += int((out[:, len(cols):].argmax(1) == data.ply[idx]).sum())
    net.train()
    e = torch.cat(errs).mean(0)
    return e, hits / len(data)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--kind", required=True)
    ap.add_argument("--param", help="the label of a per-parameter network (kind param)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--name")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--batch", type=int, default=16)
    # The seed trained 1000 epochs at 1e-4 (its flyaway network at 1e-3); a budget of tens of
    # epochs needs the larger rate, decayed to zero by a cosine.
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--width", type=int, default=16)
    ap.add_argument("--lambda-latent", type=float, default=1.0)
    ap.add_argument("--lambda-recon", type=float, default=1.0)
    ap.add_argument("--downsample", type=int, default=1,
                    help="average-pool the photos by this factor first (the Fig. 5.14 resolution ablation)")
    ap.add_argument("--limit", type=int, help="use only the first N images of each split (tests)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()

    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    name = a.name or (f"param_{a.param}" if a.kind == "param" else a.kind)
    os.makedirs(a.out, exist_ok=True)

    train = yarnnet.YarnSet(a.data, "train", limit=a.limit, downsample=a.downsample)
    val = yarnnet.YarnSet(a.data, "val", limit=a.limit, downsample=a.downsample)
    meta, labels = train.meta, train.labels
    crop = tuple(meta["crop_size"])
    cols, ply = yarnnet.kind_outputs(a.kind, labels, a.param)
    real = None
    latent, recon = a.kind in ("reg_latent", "reg_latent_ae"), a.kind in ("reg_ae", "reg_latent_ae")
    if latent or recon:
        real = yarnnet.YarnSet(a.data, "unlabeled", photo="photo_curves.png", labelled=False, limit=a.limit,
                              downsample=a.downsample)
    nply = yarnnet.PLY_CLASSES[1] - yarnnet.PLY_CLASSES[0] + 1
    net = yarnnet.YarnNet(len(cols) + (nply if ply else 0), a.width, decoder=recon)
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)
    steps_per_epoch = max(1, len(train) // a.batch)
    total = steps_per_epoch * a.epochs
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: 0.5 * (1 + math.cos(math.pi * min(s, total) / total)))

    ckpt_path = os.path.join(a.out, name + ".pt")
    start, best, history, sma = 0, None, [], []
    if os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path)
        if ck["args"] != vars(a):
            raise SystemExit(f"{ckpt_path}: a checkpoint of another run (remove it to start over)")
        net.load_state_dict(ck["net"])
        opt.load_state_dict(ck["opt"])
        sched.load_state_dict(ck["sched"])
        start, best, history, sma = ck["epoch"], ck["best"], ck["history"], ck["sma"]
        rng = np.random.default_rng([a.seed, start])
        torch.manual_seed(a.seed + start)
        log(f"{name}: resumed after epoch {start}")
    cols_t = torch.tensor(cols)
    t0 = time.time()
    for epoch in range(start, a.epochs):
        order = rng.permutation(len(train))
        sums = {"regress": 0.0, "latent": 0.0, "recon": 0.0}
        for step in range(steps_per_epoch):
            idx = order[step * a.batch:(step + 1) * a.batch]
            x = train.batch(idx, crop, rng)
            z = net.encoder(x)
            out = net.head(z)
            loss = (out[:, :len(cols)] - train.y[idx][:, cols_t]).abs().mean()  # Eq. 5.10
            if ply:
                loss = loss + F.cross_entropy(out[:, len(cols):], train.ply[idx])
            sums["regress"] += float(loss)
            if real is not None:
                ridx = rng.integers(0, len(real), size=len(idx))
                xr = real.batch(ridx, crop, rng)
                if latent:
                    with torch.no_grad():
                        sma.append(net.encoder(xr).mean(0))
                        sma = sma[-5:]  # the last 5 batches
                    mu = torch.stack(sma).mean(0)
                    lat = ((z - mu) ** 2).mean()  # Eq. 5.12, sg(mu): no gradient
                    loss = loss + a.lambda_latent * lat
                    sums["latent"] += float(lat)
                if recon:
                    zr = net.encoder(xr)
                    rec = 0.0
                    for xi, zi in ((x, z), (xr, zr)):  # Eq. 5.11 on synthetic and real
                        y = net.decoder(zi)
                        rec = rec + F.mse_loss(y, F.adaptive_avg_pool2d(xi, y.shape[-2:]))
                    loss = loss + a.lambda_recon * rec
                    sums["recon"] += float(rec)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        err, acc = evaluate(net, val, cols, ply, crop)
        vl = float(err.mean())
        history.append({"epoch": epoch + 1, "val_l1": vl, "ply_accuracy": acc,
                        **{k: v / steps_per_epoch for k, v in sums.items() if v}})
        if best is None or vl < best["val_l1"]:
            best = {"epoch": epoch + 1, "val_l1": vl, "state": {k: v.clone() for k, v in net.state_dict().items()}}
        torch.save({"args": vars(a), "net": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                    "epoch": epoch + 1, "best": best, "history": history, "sma": sma}, ckpt_path + ".tmp")
        os.replace(ckpt_path + ".tmp", ckpt_path)
        done = epoch + 1 - start
        eta = (time.time() - t0) / done * (a.epochs - epoch - 1)
        log(f"{name}: epoch {epoch + 1}/{a.epochs} train {sums['regress'] / steps_per_epoch:.4f} val L1 {vl:.4f}"
            + (f" plies {acc:.2f}" if ply else "") + f" (elapsed {fmt(time.time() - t0)}, eta {fmt(eta)})")

    net.load_state_dict(best["state"])
    net.eval()
    export(net, name, a, meta, labels, cols, ply, best, history, time.time() - t0, len(train))


def export(net, name, a, meta, labels, cols, ply, best, history, seconds, train_images):
    """NAME.onnx (batch 1, opset 13: what OpenCV 4.6's dnn reads) and NAME.json beside it."""
    cw, ch = meta["crop_size"]

    class Inference(torch.nn.Module):
        def __init__(self, n):
            super().__init__()
            self.n = n

        def forward(self, x):
            return self.n.head(self.n.encoder(x))

    onnx_path = os.path.join(a.out, name + ".onnx")
    torch.onnx.export(Inference(net), torch.zeros(1, 3, ch, cw), onnx_path + ".tmp", opset_version=13,
                      input_names=["image"], output_names=["params"], do_constant_folding=True)
    os.replace(onnx_path + ".tmp", onnx_path)
    nply = yarnnet.PLY_CLASSES[1] - yarnnet.PLY_CLASSES[0] + 1
    entry = {
        "name": name, "kind": a.kind, "file": name + ".onnx",
        "outputs": [{k: labels[i][k] for k in ("key", "symbol", "group", "integer", "lo", "hi")} for i in cols],
        "ply_logits": {"offset": len(cols), "count": nply, "first": yarnnet.PLY_CLASSES[0]} if ply else None,
        "input": {"width": cw, "height": ch, "pixels": "RGB, 2 * v / 255 - 1", "crop": "center",
                  "mm_per_pixel": meta["mm_per_pixel"], "image_size": meta["image_size"]},
        "training": {"dataset_seed": meta["seed"], "train_images": train_images, "epochs": a.epochs, "best_epoch": best["epoch"],
                     "val_l1": best["val_l1"], "batch": a.batch, "lr": a.lr, "width": a.width, "seed": a.seed,
                     "lambda_latent": a.lambda_latent if "latent" in a.kind else None,
                     "lambda_recon": a.lambda_recon if a.kind.endswith("_ae") else None,
                     "seconds": round(seconds, 1), "history": history},
    }
    with open(os.path.join(a.out, name + ".json.tmp"), "w") as f:
        json.dump(entry, f, indent=2)
    os.replace(os.path.join(a.out, name + ".json.tmp"), os.path.join(a.out, name + ".json"))
    log(f"{name}: best epoch {best['epoch']} (val L1 {best['val_l1']:.4f}); wrote {onnx_path}")


if __name__ == "__main__":
    main()
