"""A convolutional autoencoder of knit-fabric image crops, and the latent pruning of Algorithm 1
(Trunz et al. 2022, Sec. 3.4).

Data: the photos of a `knitbench generate` set (knitted patches of many charts, yarns, colours,
lights and cameras, rendered by knitrender). Each photo is averaged down by 2 (a stitch is then
16-23 px) and cut into 32x32 RGB crops in [0, 1]: random crops of the training photos, a fixed
grid of crops of the held-out photos. Photos are split by case, so no validation crop shares a
photo with a training crop.

Network: encoder conv(3->w, 4, 2) ELU conv(w->2w) ELU conv(2w->4w) ELU (32 -> 4 px), flattened,
linear to the latent vector z of size n; decoder linear n -> 4w x 4 x 4, ELU, three transposed
convolutions (4, 2) back to 32x32x3 with a linear output. The latent baseline of the Shapley
analysis is 0 (Sec. 3.3), the value a dimension has once its decoder column is removed: pruning
keeps the rows of the encoder's last layer and the columns of the decoder's first layer that
belong to the kept dimensions (Algorithm 1, step 6), so the pruned network decodes exactly what
the full one decodes with the other dimensions at 0.
"""
import json
import os

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

CROP = 32      # crop side after the 2x reduction (px)
REDUCE = 2     # photos are averaged down by this factor first


def load_photos(data):
    """The knitbench cases of DATA that are complete (truth.json is written last), in case order,
    each as an HxWx3 float32 array in [0, 1], averaged down by REDUCE."""
    cases = sorted(d for d in os.listdir(data) if os.path.isfile(os.path.join(data, d, "truth.json")))
    if not cases:
        raise SystemExit(f"{data}: no knitbench case (DIR/case_*/truth.json and photo.png) found")
    photos = []
    for c in cases:
        path = os.path.join(data, c, "photo.png")
        try:
            im = Image.open(path).convert("RGB")
        except OSError as e:
            raise SystemExit(f"{path}: not a readable image ({e})")
        w, h = im.size
        if w < REDUCE * CROP or h < REDUCE * CROP:
            raise SystemExit(f"{path}: {w}x{h} is smaller than one {REDUCE * CROP}x{REDUCE * CROP} crop")
        a = np.asarray(im, dtype=np.float32) / 255.0
        h2, w2 = h // REDUCE * REDUCE, w // REDUCE * REDUCE
        a = a[:h2, :w2].reshape(h2 // REDUCE, REDUCE, w2 // REDUCE, REDUCE, 3).mean(axis=(1, 3))
        photos.append(a)
    return cases, photos


class FabricSet:
    """Training photos (random crops) and held-out photos (a fixed grid of crops): the last
    `val_photos` cases of the set are held out."""

    def __init__(self, data, val_photos):
        self.cases, photos = load_photos(data)
        if len(photos) <= val_photos:
            raise SystemExit(f"{data}: {len(photos)} photos, but {val_photos} are held out for validation "
                             "and at least one is needed for training")
        self.train = photos[:len(photos) - val_photos]
        held = photos[len(photos) - val_photos:]
        crops = []
        for p in held:  # every crop of a grid with a stride of half a crop
            for y in range(0, p.shape[0] - CROP + 1, CROP // 2):
                for x in range(0, p.shape[1] - CROP + 1, CROP // 2):
                    crops.append(p[y:y + CROP, x:x + CROP])
        self.val = torch.from_numpy(np.stack(crops).transpose(0, 3, 1, 2).copy())

    def random_crops(self, count, rng):
        """`count` crops from the training photos, each photo drawn in proportion to its area."""
        areas = np.array([(p.shape[0] - CROP + 1) * (p.shape[1] - CROP + 1) for p in self.train], dtype=np.float64)
        which = rng.choice(len(self.train), size=count, p=areas / areas.sum())
        out = np.empty((count, CROP, CROP, 3), dtype=np.float32)
        for i, k in enumerate(which):
            p = self.train[k]
            y = rng.integers(0, p.shape[0] - CROP + 1)
            x = rng.integers(0, p.shape[1] - CROP + 1)
            out[i] = p[y:y + CROP, x:x + CROP]
        return torch.from_numpy(out.transpose(0, 3, 1, 2).copy())


class FabricAE(nn.Module):
    def __init__(self, latent, width=16):
        super().__init__()
        w = width
        self.latent, self.width = latent, width
        self.conv = nn.Sequential(nn.Conv2d(3, w, 4, 2, 1), nn.ELU(), nn.Conv2d(w, 2 * w, 4, 2, 1), nn.ELU(),
                                  nn.Conv2d(2 * w, 4 * w, 4, 2, 1), nn.ELU())
        self.to_z = nn.Linear(4 * w * 16, latent)
        self.from_z = nn.Linear(latent, 4 * w * 16)
        self.deconv = nn.Sequential(nn.ELU(), nn.ConvTranspose2d(4 * w, 2 * w, 4, 2, 1), nn.ELU(),
                                    nn.ConvTranspose2d(2 * w, w, 4, 2, 1), nn.ELU(), nn.ConvTranspose2d(w, 3, 4, 2, 1))

    def encode(self, x):
        return self.to_z(self.conv(x).flatten(1))

    def decode(self, z):
        return self.deconv(self.from_z(z).view(-1, 4 * self.width, 4, 4))

    def forward(self, x):
        return self.decode(self.encode(x))


PRUNED_PARAMS = {"to_z.weight": 0, "to_z.bias": 0, "from_z.weight": 1}  # parameter -> axis of the latent


def prune(net, keep, opt_state=None):
    """Algorithm 1, step 6: a network of len(keep) latent dimensions that keeps the encoder rows
    and decoder columns of `keep` (in that order), and the Adam moments sliced the same way so
    that training resumes where it was."""
    keep_t = torch.tensor(list(keep), dtype=torch.long)
    return sliced(net, FabricAE(len(keep), net.width), {k: (axis, keep_t) for k, axis in PRUNED_PARAMS.items()}, opt_state)


def sliced(net, small, axes, opt_state=None):
    """`small` loaded with net's parameters, those named in `axes` cut to the indices given
    (name -> (axis, indices)), and the Adam moments of opt_state cut the same way."""
    state = {k: (v.index_select(*axes[k]) if k in axes else v).clone() for k, v in net.state_dict().items()}
    small.load_state_dict(state)
    if opt_state is None:
        return small, None
    names = [n for n, _ in net.named_parameters()]
    opt_state = {"state": {i: dict(s) for i, s in opt_state["state"].items()}, "param_groups": opt_state["param_groups"]}
    for i, n in enumerate(names):
        if n in axes and i in opt_state["state"]:
            for m in ("exp_avg", "exp_avg_sq"):
                opt_state["state"][i][m] = opt_state["state"][i][m].index_select(*axes[n]).clone()
    return small, opt_state


def mse(net, x, batch=512):
    """Mean squared error per pixel and channel of the reconstruction of x (values in [0, 1])."""
    net.eval()
    total = 0.0
    with torch.no_grad():
        for s in range(0, len(x), batch):
            xb = x[s:s + batch]
            total += float(((net(xb) - xb) ** 2).sum())
    return total / x.numel()


def encode_all(net, x, batch=512):
    net.eval()
    with torch.no_grad():
        return torch.cat([net.encode(x[s:s + batch]) for s in range(0, len(x), batch)])


def decode_mse(net, z, x, batch=512):
    """MSE of decoding the latent vectors z against the crops x."""
    net.eval()
    total = 0.0
    with torch.no_grad():
        for s in range(0, len(z), batch):
            total += float(((net.decode(z[s:s + batch]) - x[s:s + batch]) ** 2).sum())
    return total / x.numel()


class DecoderOnly(nn.Module):
    """The coalition function of the Shapley analysis: [batch, n] latents -> [batch, 3*32*32]."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, z):
        return self.net.decode(z).flatten(1)


def export_decoder(net, path):
    """The decoder as ONNX (opset 13, a dynamic batch), what `knitlatent shapley` runs."""
    net.eval()
    torch.onnx.export(DecoderOnly(net), torch.zeros(2, net.latent), path + ".tmp", opset_version=13,
                      input_names=["z"], output_names=["image"], dynamic_axes={"z": {0: "batch"}, "image": {0: "batch"}},
                      do_constant_folding=True)
    os.replace(path + ".tmp", path)


def save_json(path, obj):
    with open(path + ".tmp", "w") as f:
        json.dump(obj, f, indent=2)
    os.replace(path + ".tmp", path)


def save_npy(path, array):
    with open(path + ".tmp", "wb") as f:
        np.save(f, array)
    os.replace(path + ".tmp", path)
