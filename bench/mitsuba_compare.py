#!/usr/bin/env python3
"""Side-by-side comparison of knitrender with Mitsuba 3 on the same fiber medium.

knitrender exports its voxel medium (--export-mitsuba: sigma_t.vol, S.vol, scene.json); this
script builds the same scene for Mitsuba 3 (heterogeneous medium with the sggx or isotropic
phase function, volpath integrator, directional + constant emitters, diffuse ground), renders
both at several sample counts, and reports (a) the time ratio at equal spp and (b) the time
each needs to reach the same RMSE against a converged knitrender reference. Both renderers
model the same transport: with SGGX, Mitsuba's heterogeneous medium multiplies sigma_t by the
phase function's projected area, as knitrender's microflake extinction does.

Run: bench/mitsuba-compare.sh (sets up Mitsuba in a venv).
"""
import argparse, json, os, subprocess, sys, time

import numpy as np


def read_exr(path):
    import mitsuba as mi
    bmp = mi.Bitmap(path)
    return np.array(bmp, dtype=np.float64)[..., :3]


def knitrender(exe, scene, out, spp, seed, extra=()):
    cmd = [exe, scene, "-q", "--spp", str(spp), "--seed", str(seed), "-o", out, "--threads", "2", *extra]
    subprocess.run(cmd, check=True)
    import mitsuba as mi
    t = float(mi.Bitmap(out).metadata()["knit:render_time_s"])
    return read_exr(out), t


def mitsuba_scene(desc_path, spp):
    import mitsuba as mi
    d = json.load(open(desc_path))
    base = os.path.dirname(desc_path)
    T = mi.ScalarTransform4f
    cam = d["camera"]
    med = d["medium"]
    lo, hi = np.array(med["bbox_min"]), np.array(med["bbox_max"])
    grid_xf = T().translate(lo.tolist()).scale((hi - lo).tolist())
    medium = {
        "type": "heterogeneous",
        "sigma_t": {"type": "gridvolume", "filename": os.path.join(base, "sigma_t.vol"), "filter_type": "nearest",
                    "to_world": grid_xf},
        "albedo": {"type": "constvolume", "value": {"type": "rgb", "value": med["albedo"]}},
        "scale": 1.0,
        "phase": {"type": "sggx", "S": {"type": "gridvolume", "filename": os.path.join(base, "S.vol"),
                                        "filter_type": "nearest", "to_world": grid_xf}}
        if d.get("phase") == "sggx" else {"type": "isotropic"},
    }
    scene = {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": d["integrator"]["max_depth"] + 1,
                       "rr_depth": d["integrator"]["rr_depth"] + 1},
        "sensor": {
            "type": "perspective", "fov": cam["fov_deg"], "fov_axis": "y",
            "to_world": T().look_at(origin=cam["position"], target=cam["target"], up=cam["up"]),
            "film": {"type": "hdrfilm", "width": cam["resolution"][0], "height": cam["resolution"][1],
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "medium_box": {"type": "cube", "to_world": T().translate(((lo + hi) / 2).tolist()).scale(((hi - lo) / 2).tolist()),
                       "bsdf": {"type": "null"}, "interior": medium},
    }
    for i, l in enumerate(d["lights"]):
        if l["type"] == "sun":
            scene[f"light{i}"] = {"type": "directional", "direction": (-np.array(l["direction"])).tolist(),
                                  "irradiance": {"type": "rgb", "value": l["irradiance"]}}
        elif l["type"] == "environment":
            scene[f"light{i}"] = {"type": "constant", "radiance": {"type": "rgb", "value": l["radiance"]}}
        else:
            scene[f"light{i}"] = {"type": "sphere", "center": l["position"], "radius": l["radius_mm"],
                                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": l["radiance"]}}}
    g = d["ground"]
    if g["enabled"]:
        c = ((lo + hi) / 2).tolist()
        scene["ground"] = {"type": "rectangle", "to_world": T().translate([c[0], c[1], g["height_mm"]]).scale([1000, 1000, 1]),
                           "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": g["albedo"]}}}
    return scene


def mitsuba_render(variant, desc, spp, seed, out):
    import mitsuba as mi
    mi.set_variant(variant)
    scene = mi.load_dict(mitsuba_scene(desc, spp))
    mi.render(scene, spp=1, seed=seed + 1000)  # warm-up (JIT compilation for llvm)
    t0 = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=seed)
    if variant.startswith("llvm"):
        import drjit as dr
        dr.eval(img)
        dr.sync_thread()
    t = time.perf_counter() - t0
    mi.util.write_bitmap(out, img)
    return np.array(img, dtype=np.float64)[..., :3], t


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def time_at_rmse(points, target):
    """Log-log interpolation of time against RMSE through (rmse, time) points."""
    pts = sorted(points)
    for (e0, t0), (e1, t1) in zip(pts, pts[1:]):
        if e0 <= target <= e1:
            w = (np.log(target) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(t0) + w * (np.log(t1) - np.log(t0))))
    # Outside the measured range: extrapolate with the Monte Carlo rate, time ~ 1 / rmse^2.
    e, t = min(pts, key=lambda p: abs(np.log(p[0] / target)))
    return t * (e / target) ** 2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--knitrender", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--spp", default="1,4,16")
    ap.add_argument("--ref-spp", type=int, default=1024)
    ap.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    desc = os.path.join(a.out, "mitsuba", "scene.json")
    ref, tref = knitrender(a.knitrender, a.scene, os.path.join(a.out, "reference.exr"), a.ref_spp, 1,
                           ["--export-mitsuba", os.path.join(a.out, "mitsuba")])
    print(f"reference: knitrender {a.ref_spp} spp, {tref:.1f} s, mean {ref.mean():.4f}")
    spps = [int(s) for s in a.spp.split(",")]
    rows, curves = [], {}
    for spp in spps:
        img, t = knitrender(a.knitrender, a.scene, os.path.join(a.out, f"knitrender_{spp}.exr"), spp, 2)
        rows.append(("knitrender", spp, t, rmse(img, ref), img.mean()))
    for v in a.variants.split(","):
        for spp in spps:
            try:
                img, t = mitsuba_render(v, desc, spp, 3, os.path.join(a.out, f"mitsuba_{v}_{spp}.exr"))
            except Exception as e:  # report and go on with the other variants
                print(f"mitsuba {v}: {e}", file=sys.stderr)
                break
            rows.append((f"mitsuba {v}", spp, t, rmse(img, ref), img.mean()))
    print(f"{'renderer':<24}{'spp':>6}{'time s':>10}{'RMSE':>10}{'mean':>10}")
    for r in rows:
        print(f"{r[0]:<24}{r[1]:>6}{r[2]:>10.2f}{r[3]:>10.4f}{r[4]:>10.4f}")
        curves.setdefault(r[0], []).append((r[3], r[2]))
    ours = curves["knitrender"]
    target = sorted(ours)[0][0]  # the RMSE of knitrender's largest spp
    t_ours = time_at_rmse(ours, target)
    print(f"\nat RMSE {target:.4f}: knitrender {t_ours:.2f} s")
    for name, pts in curves.items():
        if name == "knitrender":
            continue
        same_spp = {spp: t for (n, spp, t, _, _) in rows if n == name}
        ours_spp = {spp: t for (n, spp, t, _, _) in rows if n == "knitrender"}
        ratio_spp = np.mean([same_spp[s] / ours_spp[s] for s in same_spp])
        t_m = time_at_rmse(pts, target)
        print(f"{name}: {t_m:.2f} s at that RMSE ({t_m / t_ours:.1f}x knitrender's time); "
              f"{ratio_spp:.1f}x knitrender's time at equal spp")


if __name__ == "__main__":
    main()
