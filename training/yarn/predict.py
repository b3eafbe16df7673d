#!/usr/bin/python3
"""The PyTorch side of the networks on one photo, for the check against knityarn infer.

  predict.py MODELS PHOTO [--downsample K] -o OUTPUTS.json

For every NAME.json in MODELS: the best epoch's weights from NAME.pt, the centered crop of
the photo, the raw outputs (the form of `knityarn infer --outputs`).
"""
import argparse
import json
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import yarnnet  # noqa: E402


def load_network(models, name):
    """The trained network NAME of MODELS (its best epoch) in eval mode, and its description."""
    entry = json.load(open(os.path.join(models, name + ".json")))
    ck = torch.load(os.path.join(models, name + ".pt"))
    a = ck["args"]
    outs = len(entry["outputs"]) + (entry["ply_logits"]["count"] if entry["ply_logits"] else 0)
    net = yarnnet.YarnNet(outs, a["width"], decoder=a["kind"].endswith("_ae"))
    net.load_state_dict(ck["best"]["state"])
    net.eval()
    return net, entry


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models")
    ap.add_argument("photo")
    ap.add_argument("--downsample", type=int, default=1)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args()
    torch.set_num_threads(1)
    img = yarnnet.to_input(yarnnet.load_png(a.photo, a.downsample))
    res = {}
    for f in sorted(os.listdir(a.models)):
        if not f.endswith(".json"):
            continue
        name = f[:-5]
        net, entry = load_network(a.models, name)
        x = yarnnet.center_crop(img, entry["input"]["height"], entry["input"]["width"])
        with torch.no_grad():
            res[name] = net(x[None])[0].tolist()
    with open(a.output, "w") as fo:
        json.dump(res, fo, indent=2)


if __name__ == "__main__":
    main()
