"""Networks and data of the yarn parameter inference (Trunz et al. 2023, Sec. 5.5).

The encoder f is ResNet-18's convolution stack (He et al. 2015; BasicBlocks, layers
[2, 2, 2, 2]) with the average pool moved into the regression head, so the latent code is the
stack's output tensor (Sec. 5.5.1, "Network Architecture"). Its base width is a parameter
(the seed's 64; 16 here by default, a sixteenth of the multiply-adds, for 2 CPU cores).
The head h is the seed's two-layer MLP (hidden 512, ELU). The decoder d of Reg^ae is four
transposed convolutions with the seed's channel ratios (256:128:64:3 at width 64) and ReLU,
ReLU, ReLU, Tanh; each doubles the resolution (kernel 4, stride 2), so it reconstructs the
input at 1/2 of its resolution (the seed's "kernel 2, stride k/2 = 1" cannot reach the
image's size from a 1/32 code). Pixels are mapped to [-1, 1], Tanh's range.
"""
import json
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

PLY_CLASSES = (2, 6)  # Sec. 5.5.1: the ply count is a softmax over 2..6 plies


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.c1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.b1 = nn.BatchNorm2d(cout)
        self.c2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.b2 = nn.BatchNorm2d(cout)
        self.down = None
        if stride != 1 or cin != cout:
            self.down = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.b1(self.c1(x)))
        y = self.b2(self.c2(y))
        return F.relu(y + (x if self.down is None else self.down(x)))


class Encoder(nn.Module):
    """ResNet-18 without its pool and classifier: image -> latent tensor (8w x H/32 x W/32)."""

    def __init__(self, width=16):
        super().__init__()
        w = width
        self.stem = nn.Sequential(nn.Conv2d(3, w, 7, 2, 3, bias=False), nn.BatchNorm2d(w), nn.ReLU(inplace=True),
                                  nn.MaxPool2d(3, 2, 1))
        layers, cin = [], w
        for i, cout in enumerate((w, 2 * w, 4 * w, 8 * w)):
            stride = 1 if i == 0 else 2
            layers += [BasicBlock(cin, cout, stride), BasicBlock(cout, cout, 1)]
            cin = cout
        self.layers = nn.Sequential(*layers)
        self.channels = cin

    def forward(self, x):
        return self.layers(self.stem(x))


class Head(nn.Module):
    """Average pool + the seed's MLP (hidden 512, ELU)."""

    def __init__(self, cin, outputs):
        super().__init__()
        self.fc1 = nn.Linear(cin, 512)
        self.fc2 = nn.Linear(512, outputs)

    def forward(self, z):
        return self.fc2(F.elu(self.fc1(z.mean(dim=(2, 3)))))


class Decoder(nn.Module):
    def __init__(self, cin, width=16):
        super().__init__()
        chans = (4 * width, 2 * width, width, 3)
        layers, c = [], cin
        for i, cout in enumerate(chans):
            layers.append(nn.ConvTranspose2d(c, cout, 4, 2, 1))
            layers.append(nn.ReLU(inplace=True) if i < 3 else nn.Tanh())
            c = cout
        self.net = nn.Sequential(*layers)

    def forward(self, z):
        return self.net(z)


class YarnNet(nn.Module):
    """Encoder + regression head (+ decoder for Reg^ae). forward(x) -> the head's outputs."""

    def __init__(self, outputs, width=16, decoder=False):
        super().__init__()
        self.encoder = Encoder(width)
        self.head = Head(self.encoder.channels, outputs)
        self.decoder = Decoder(self.encoder.channels, width) if decoder else None

    def forward(self, x):
        return self.head(self.encoder(x))


# ---------------------------------------------------------------------------------------
# Data: dataset.json (written by `knityarn dataset`), label.json per sample, PNG photos.

def load_png(path, downsample=1):
    """uint8 H x W x 3, exactly as OpenCV's imread (converted to RGB) reads it in C++; with
    downsample k, the mean of each k x k block rounded to the nearest integer, which is what
    OpenCV's INTER_AREA gives for an integer factor (knityarn infer --mm-per-pixel)."""
    img = np.array(Image.open(path).convert("RGB"), dtype=np.uint8)
    if downsample > 1:
        k = downsample
        h, w = img.shape[0] // k * k, img.shape[1] // k * k
        blocks = img[:h, :w].reshape(h // k, k, w // k, k, 3).astype(np.float64).mean(axis=(1, 3))
        img = np.floor(blocks + 0.5).astype(np.uint8)
    return img


def dataset_meta(root, downsample=1):
    """dataset.json, with sizes and scale as the networks see them after downsampling."""
    meta = json.load(open(os.path.join(root, "dataset.json")))
    if downsample > 1:
        meta["image_size"] = [v // downsample for v in meta["image_size"]]
        meta["crop_size"] = [v // downsample for v in meta["crop_size"]]
        meta["mm_per_pixel"] = meta["mm_per_pixel"] * downsample
    return meta


def to_input(u8):
    """uint8 H x W x 3 -> float32 3 x H x W in [-1, 1] (the decoder's Tanh range)."""
    return (torch.from_numpy(np.ascontiguousarray(u8)).permute(2, 0, 1).float() * (2.0 / 255.0)) - 1.0


def center_crop(img, ch, cw):
    """The crop knityarn infer takes: centered, the left/top offset rounded down."""
    h, w = img.shape[-2:]
    y, x = (h - ch) // 2, (w - cw) // 2
    return img[..., y:y + ch, x:x + cw]


class YarnSet:
    """One split held in memory as uint8 images (a few hundred 500x150 photos are ~100 MB)."""

    def __init__(self, root, split, photo="photo.png", labelled=True, limit=None, downsample=1):
        self.meta = dataset_meta(root, downsample)
        self.labels = self.meta["labels"]
        d = os.path.join(root, split)
        names = sorted(n for n in os.listdir(d) if os.path.exists(os.path.join(d, n, photo)))
        if limit:
            names = names[:limit]
        if not names:
            raise SystemExit(f"{d}: no rendered {photo} (render the dataset with knitfarm run {root})")
        self.names = names
        self.images = torch.stack([torch.from_numpy(load_png(os.path.join(d, n, photo), downsample)) for n in names])
        self.y = self.ply = self.values = None
        if labelled:
            lab = [json.load(open(os.path.join(d, n, "label.json"))) for n in names]
            keys = [l["key"] for l in self.labels]
            self.y = torch.tensor([[l["labels"][k] for k in keys] for l in lab], dtype=torch.float32)
            self.values = torch.tensor([[l["values"][k] for k in keys] for l in lab], dtype=torch.float64)
            self.ply = torch.tensor([l["ply_count"] - PLY_CLASSES[0] for l in lab], dtype=torch.long)

    def __len__(self):
        return len(self.names)

    def batch(self, idx, crop, rng=None):
        """Images idx as network inputs: random crops when rng is given (training), else centered."""
        cw, ch = crop
        out = []
        for i in idx:
            img = self.images[i]
            h, w = img.shape[:2]
            if rng is None:
                y, x = (h - ch) // 2, (w - cw) // 2
            else:
                y, x = int(rng.integers(0, h - ch + 1)), int(rng.integers(0, w - cw + 1))
            out.append(to_input(img[y:y + ch, x:x + cw].numpy()))
        return torch.stack(out)


# The network kinds of Sec. 5.5 / Table 5.2: which labels a network regresses.
def kind_outputs(kind, labels, param=None):
    """(indices into the label table, whether the ply-count logits follow)."""
    if kind in ("reg", "reg_latent", "reg_ae", "reg_latent_ae"):
        return [i for i, l in enumerate(labels) if l["group"] == "raw"], True
    if kind == "flyaway":
        return [i for i, l in enumerate(labels) if l["group"] == "flyaway"], False
    if kind == "param":
        keys = [l["key"] for l in labels]
        if param not in keys:
            raise SystemExit(f"--param {param}: expected one of {', '.join(keys)}")
        return [keys.index(param)], False
    raise SystemExit(f"--kind {kind}: expected reg, reg_latent, reg_ae, reg_latent_ae, param or flyaway")
