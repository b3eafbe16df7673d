#!/usr/bin/env python3
"""The scene of knitrender's medium export (--export-mitsuba DIR: sigma_t.vol, S.vol,
scene.json) as a Mitsuba 3 scene dictionary, for bench/peer_compare.py and
bench/mitsuba_photos.py: a heterogeneous medium with the sggx or isotropic phase function, the
volpath integrator, directional and constant emitters, a diffuse ground. Both renderers model
the same transport: with SGGX, Mitsuba's heterogeneous medium multiplies sigma_t by the phase
function's projected area, as knitrender's microflake extinction does.
"""
import json
import os

import numpy as np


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
