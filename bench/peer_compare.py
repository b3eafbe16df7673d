#!/usr/bin/env python3
"""knitrender beside pbrt-v4 and Mitsuba 3 at equal error, on the same exported fiber medium.

knitrender renders a converged reference of the scene and exports its voxel medium
(--export-mitsuba: sigma_t.vol, S.vol, scene.json); Mitsuba 3 (bench/mitsuba_scene.py's
scene: heterogeneous medium, volpath) and pbrt-v4 (bench/pbrt_scene.py: uniformgrid medium,
volpath, its default zsobol sampler and the independent one) render the same medium, lights
and ground. Each renderer runs at several sample counts; its RMSE against the reference at each
gives its error-time curve. Each peer is set against knitrender at the smallest RMSE that both
reached inside their measured ranges, each time read off its curve by log-log interpolation;
the script refuses to extrapolate and says which renderer needs more samples where no such
RMSE exists.

Times are the renderers' own render times: knitrender's knit:render_time_s (no scene build),
Mitsuba's mi.render after a warm-up, pbrt's wall time less that of the same scene rendering a
single pixel (parsing, the grid's majorants and the BVH). Two threads each.

Run: bench/peer-compare.sh (sets up Mitsuba in a venv and builds pbrt-v4).
"""
import argparse, json, os, subprocess, sys, time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pbrt_scene import write_pbrt_scene  # noqa: E402


def read_exr(path):
    import mitsuba as mi
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def knitrender(exe, scene, out, spp, seed, extra=()):
    subprocess.run([exe, scene, "-q", "--spp", str(spp), "--seed", str(seed), "-o", out, "--threads", "2", *extra], check=True)
    import mitsuba as mi
    return read_exr(out), float(mi.Bitmap(out).metadata()["knit:render_time_s"])


def mitsuba_render(variant, desc, spp, seed, out):
    import mitsuba as mi
    from mitsuba_scene import mitsuba_scene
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


def pbrt_render(exe, export_dir, out_dir, sampler, spp, seed, startup):
    scene = os.path.join(out_dir, f"pbrt_{sampler}_{spp}.pbrt")
    image = os.path.join(out_dir, f"pbrt_{sampler}_{spp}.exr")
    write_pbrt_scene(export_dir, scene, spp, sampler=sampler, image=image, seed=seed)
    t0 = time.perf_counter()
    subprocess.run([exe, "--quiet", "--nthreads", "2", scene], check=True)
    return read_exr(image), time.perf_counter() - t0 - startup


def pbrt_startup(exe, export_dir, out_dir):
    """Wall time of pbrt rendering one pixel of the scene: what it spends before rendering."""
    scene = os.path.join(out_dir, "pbrt_startup.pbrt")
    write_pbrt_scene(export_dir, scene, 1, image=os.path.join(out_dir, "pbrt_startup.exr"))
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run([exe, "--quiet", "--nthreads", "2", "--pixelbounds", "0,1,0,1", scene], check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def time_at_rmse(points, target):
    """Log-log interpolation of time against RMSE through (rmse, time) points; None outside them."""
    pts = sorted(points)
    for (e0, t0), (e1, t1) in zip(pts, pts[1:]):
        if e0 <= target <= e1:
            w = 0.0 if e1 == e0 else (np.log(target) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(t0) + w * (np.log(t1) - np.log(t0))))
    return None


def spp_list(s):
    return [int(x) for x in s.split(",") if x]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--knitrender", required=True)
    ap.add_argument("--scene", required=True, help="a knitrender scene with the isotropic phase function and grey albedos")
    ap.add_argument("--out", required=True)
    ap.add_argument("--pbrt", default="", help="pbrt-v4's executable (empty: leave pbrt out)")
    ap.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb", help="Mitsuba variants (empty: leave Mitsuba out)")
    ap.add_argument("--spp", default="1,2,4,8,16", help="knitrender's sample counts")
    ap.add_argument("--mitsuba-spp", default="4,16,64")
    ap.add_argument("--pbrt-spp", default="1,4,16,64")
    ap.add_argument("--pbrt-samplers", default="zsobol,independent")
    ap.add_argument("--ref-spp", type=int, default=1024)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    export = os.path.join(a.out, "export")
    ref, tref = knitrender(a.knitrender, a.scene, os.path.join(a.out, "reference.exr"), a.ref_spp, 1, ["--export-mitsuba", export])
    print(f"reference: knitrender {a.ref_spp} spp, {tref:.1f} s, mean {ref.mean():.4f}", flush=True)
    rows = []

    def add(name, spp, img, t):
        rows.append((name, spp, t, rmse(img, ref), float(img.mean())))
        print(f"{name:<24}{spp:>6}{t:>10.2f} s  RMSE {rows[-1][3]:.4f}  mean {rows[-1][4]:.4f}", flush=True)

    for spp in spp_list(a.spp):
        img, t = knitrender(a.knitrender, a.scene, os.path.join(a.out, f"knitrender_{spp}.exr"), spp, 2)
        add("knitrender", spp, img, t)
    if a.pbrt:
        startup = pbrt_startup(a.pbrt, export, a.out)
        print(f"pbrt startup (parse, majorants, BVH): {startup:.2f} s", flush=True)
        for sampler in a.pbrt_samplers.split(","):
            for spp in spp_list(a.pbrt_spp):
                img, t = pbrt_render(a.pbrt, export, a.out, sampler, spp, 3, startup)
                add(f"pbrt-v4 {sampler}", spp, img, t)
    desc = os.path.join(export, "scene.json")
    for v in [v for v in a.variants.split(",") if v]:
        for spp in spp_list(a.mitsuba_spp):
            try:
                img, t = mitsuba_render(v, desc, spp, 3, os.path.join(a.out, f"mitsuba_{v}_{spp}.exr"))
            except Exception as e:  # report and go on with the other variants
                print(f"mitsuba {v}: {e}", file=sys.stderr)
                break
            add(f"Mitsuba {v}", spp, img, t)

    curves = {}
    for r in rows:
        curves.setdefault(r[0], []).append((r[3], r[2]))
    print(f"\n{'renderer':<24}{'spp':>6}{'time s':>10}{'RMSE':>10}{'mean':>10}")
    for r in rows:
        print(f"{r[0]:<24}{r[1]:>6}{r[2]:>10.2f}{r[3]:>10.4f}{r[4]:>10.4f}")
    ours = curves["knitrender"]
    summary = {"reference_spp": a.ref_spp, "reference_mean": float(ref.mean()), "renderers": {}}
    failed = False
    print()
    for name, pts in curves.items():
        entry = {"points": [{"spp": r[1], "time_s": r[2], "rmse": r[3], "mean": r[4]} for r in rows if r[0] == name]}
        summary["renderers"][name] = entry
        if name == "knitrender":
            continue
        # The smallest RMSE that both this peer and knitrender reached inside their measured ranges.
        lo = max(min(e for e, _ in pts), min(e for e, _ in ours))
        hi = min(max(e for e, _ in pts), max(e for e, _ in ours))
        if lo > hi:
            who = name if min(e for e, _ in pts) > max(e for e, _ in ours) else "knitrender"
            print(f"{name}: no RMSE inside both its and knitrender's measured ranges; give {who} more samples")
            failed = True
            continue
        t_peer, t_ours = time_at_rmse(pts, lo), time_at_rmse(ours, lo)
        entry.update({"target_rmse": lo, "time_at_target_s": t_peer, "knitrender_time_at_target_s": t_ours, "ratio_to_knitrender": t_peer / t_ours})
        print(f"{name}: at RMSE {lo:.4f}, {t_peer:.2f} s against knitrender's {t_ours:.2f} s: {t_peer / t_ours:.1f}x its time")
    with open(os.path.join(a.out, "error_time.csv"), "w") as f:  # for build/bench/chart_csv
        f.write("series,seconds,rmse\n")
        for r in rows:
            f.write(f"{r[0]},{r[2]:.4g},{r[3]:.4g}\n")
    with open(os.path.join(a.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
