#!/usr/bin/env python3
"""Renders the Mitsuba 3 scenes of a knitbench set into each case's linear.exr.

`knitbench generate --export-mitsuba` writes CASE/mitsuba/ (the medium as dense VOL grids with
the SGGX phase function, and scene.json) for every case; this script renders each with
Mitsuba 3's volpath integrator (bench/mitsuba_scene.py builds the scene) at the case's spp
and writes CASE/linear.exr (written to a temporary name and renamed, so an interrupted run
leaves no half-written image), tagged knit:renderer; then it deletes the case's VOL grids,
which are large. A case that has its linear.exr is skipped, so a rerun resumes. A later
`knitbench generate` with the same arguments makes each photo from its linear.exr (sensor
effects, tone curve, truth) as it does from knitrender's render.

Run: bench/scan-mitsuba.sh (sets up Mitsuba in a venv).
"""
import argparse, glob, json, os, sys, time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mitsuba_scene import mitsuba_scene  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("set", help="a knitbench set whose cases hold mitsuba/ folders")
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("--spp", type=int, default=0, help="samples per pixel (default: each case's)")
    ap.add_argument("--keep-grids", action="store_true", help="keep the VOL grids after rendering")
    a = ap.parse_args()
    import mitsuba as mi
    mi.set_variant(a.variant)
    cases = sorted(d for d in glob.glob(os.path.join(a.set, "case_*")) if os.path.isfile(os.path.join(d, "mitsuba", "scene.json")))
    todo = [d for d in cases if not os.path.exists(os.path.join(d, "linear.exr"))]
    if not cases:
        sys.exit(f"mitsuba_photos.py: {a.set}: no case_*/mitsuba/scene.json (run knitbench generate --export-mitsuba first)")
    t_start = time.perf_counter()
    for k, d in enumerate(todo):
        desc = os.path.join(d, "mitsuba", "scene.json")
        spp = a.spp or json.load(open(desc))["integrator"]["spp"]
        t0 = time.perf_counter()
        scene = mi.load_dict(mitsuba_scene(desc, spp))
        img = mi.render(scene, spp=spp, seed=0)
        bmp = mi.Bitmap(img)
        bmp.metadata()["knit:renderer"] = f"mitsuba {mi.__version__} {a.variant} volpath sggx {spp} spp"
        tmp = os.path.join(d, "linear.tmp.exr")
        bmp.write(tmp)
        os.replace(tmp, os.path.join(d, "linear.exr"))
        if not a.keep_grids:
            for f in ("sigma_t.vol", "S.vol"):
                p = os.path.join(d, "mitsuba", f)
                if os.path.exists(p):
                    os.remove(p)
        dt = time.perf_counter() - t0
        done = k + 1
        eta = (time.perf_counter() - t_start) / done * (len(todo) - done)
        print(f"mitsuba_photos.py: {os.path.basename(d)} in {dt:.0f} s ({done}/{len(todo)}, eta {eta / 60:.0f} min)", flush=True)


if __name__ == "__main__":
    main()
