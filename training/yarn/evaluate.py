#!/usr/bin/python3
"""Table 5.2 on this project's data: L1 per parameter, in the seed's units, on the held-out
validation yarns, rendered by the voxel medium (the training's domain) and by the explicit
fiber-curve reference (the other domain).

  evaluate.py --data DATASET --models MODELS [--downsample K] -o RESULTS.json [--markdown TABLE.md]

Columns: the train set's mean (what a network that learned nothing scores), Reg, Reg^ae,
Reg_latent, Reg_latent^ae (whichever MODELS holds) and "parameter specific" (the per-parameter networks for
their labels, Reg's values for the others, as knityarn infer combines them). The ply count is
reported as the share of yarns whose count is right. The flyaway network gets a table of its own.
"""
import argparse
import json
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import predict  # noqa: E402
import yarnnet  # noqa: E402


def outputs(net, entry, data, crop, batch=32):
    res = []
    with torch.no_grad():
        for s in range(0, len(data), batch):
            res.append(net(data.batch(range(s, min(len(data), s + batch)), crop)))
    return torch.cat(res).numpy().astype(np.float64)


def to_units(label, v):
    x = np.clip(label["lo"] + v * (label["hi"] - label["lo"]), label["lo"], label["hi"])
    return np.round(x) if label["integer"] else x


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--downsample", type=int, default=1)
    ap.add_argument("--limit", type=int)
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--markdown")
    a = ap.parse_args()
    torch.set_num_threads(2)

    train = yarnnet.YarnSet(a.data, "train", limit=a.limit, downsample=a.downsample)
    labels = train.labels
    keys = [l["key"] for l in labels]
    domains = {"voxels": yarnnet.YarnSet(a.data, "val", limit=a.limit, downsample=a.downsample),
               "curves": yarnnet.YarnSet(a.data, "val", photo="photo_curves.png", limit=a.limit, downsample=a.downsample)}
    crop = tuple(train.meta["crop_size"])
    mean = train.y.mean(0).numpy().astype(np.float64)
    ply_mode = int(torch.bincount(train.ply).argmax())

    names = sorted(f[:-5] for f in os.listdir(a.models) if f.endswith(".json") and os.path.exists(
        os.path.join(a.models, f[:-5] + ".pt")))
    nets = {n: predict.load_network(a.models, n) for n in names}
    results = {"dataset": os.path.abspath(a.data), "models": os.path.abspath(a.models), "downsample": a.downsample,
               "val_yarns": len(domains["voxels"]), "columns": {}}
    errs = {}
    for dom, data in domains.items():
        truth = data.values.numpy()
        per_net = {n: outputs(net, e, data, crop) for n, (net, e) in nets.items()}
        se = {}

        def l1(name, key, err):
            """Mean absolute error; its standard error over the yarns goes to se[name][key]."""
            se.setdefault(name, {})[key] = float(err.std(ddof=1) / np.sqrt(len(err)))
            errs.setdefault(dom, {}).setdefault(name, {})[key] = err
            return float(err.mean())

        cols = {"train mean": {k: l1("train mean", k, np.abs(to_units(labels[i], np.full(len(data), mean[i])) - truth[:, i]))
                               for i, k in enumerate(keys)}}
        cols["train mean"]["ply_count"] = float((data.ply.numpy() == ply_mode).mean())

        def column(title, net_name, override=()):
            col = {}
            if net_name is None:
                return column_params(title, col, override)
            out, entry = per_net[net_name], nets[net_name][1]
            for j, o in enumerate(entry["outputs"]):
                i = keys.index(o["key"])
                col[o["key"]] = l1(title, o["key"], np.abs(to_units(labels[i], out[:, j]) - truth[:, i]))
            if entry["ply_logits"]:
                p = entry["ply_logits"]
                pred = out[:, p["offset"]:p["offset"] + p["count"]].argmax(1)
                col["ply_count"] = float((pred == data.ply.numpy()).mean())
            return column_params(title, col, override)

        def column_params(title, col, override):
            for pn in override:
                e = nets[pn][1]
                k = e["outputs"][0]["key"]
                col[k] = l1(title, k, np.abs(to_units(labels[keys.index(k)], per_net[pn][:, 0]) - truth[:, keys.index(k)]))
            return col

        params = [n for n in names if nets[n][1]["kind"] == "param"]
        for raw, title in (("reg", "Reg"), ("reg_ae", "Reg^ae"), ("reg_latent", "Reg_latent"),
                           ("reg_latent_ae", "Reg_latent^ae")):
            if raw in nets:
                cols[title] = column(title, raw)
        if params:
            cols["parameter specific"] = column("parameter specific", "reg" if "reg" in nets else None, params)
        if "flyaway" in nets:
            cols["flyaway"] = column("flyaway", "flyaway")
        results["columns"][dom] = cols
        results.setdefault("standard_errors", {})[dom] = se
    # The domain penalty per yarn (curve render's error less the voxel render's, the same yarns)
    # with its standard error.
    results["domain_penalty"] = {
        name: {k: {"mean": float((e - errs["voxels"][name][k]).mean()),
                   "se": float((e - errs["voxels"][name][k]).std(ddof=1) / np.sqrt(len(e)))}
               for k, e in cols.items()}
        for name, cols in errs["curves"].items()}
    with open(a.output, "w") as f:
        json.dump(results, f, indent=2)
    if a.markdown:
        with open(a.markdown, "w") as f:
            f.write(markdown(results, labels))
    print(markdown(results, labels))


def markdown(res, labels):
    sym = {l["key"]: l["symbol"] for l in labels}
    group = {l["key"]: l["group"] for l in labels}
    lines = []
    for title, keep in (("raw yarn", lambda c: c != "flyaway"), ("flyaways", lambda c: c in ("train mean", "flyaway"))):
        cols = [c for c in res["columns"]["voxels"] if keep(c)]
        rows = [k for k in list(sym) + ["ply_count"] if (k == "ply_count" and title == "raw yarn") or
                (k in group and group[k] == ("raw" if title == "raw yarn" else "flyaway"))]
        lines.append(f"{title}: L1 in the seed's units (ply count: share right), {res['val_yarns']} validation yarns, "
                     "voxel renders / curve renders")
        lines.append("")
        lines.append("| parameter | " + " | ".join(cols) + " |")
        lines.append("| --- |" + " --- |" * len(cols))
        for k in rows:
            cells = []
            for c in cols:
                v, w = res["columns"]["voxels"][c].get(k), res["columns"]["curves"][c].get(k)
                cells.append("—" if v is None else f"{v:.4g} / {w:.4g}")
            lines.append(f"| {sym.get(k, 'n (plies)')} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
