#!/usr/bin/env python3
"""The scene of knitrender's medium export (--export-mitsuba DIR: sigma_t.vol, scene.json) as a
pbrt-v4 scene file, for bench/peer_compare.py.

The medium is pbrt-v4's "uniformgrid" (GridMedium: delta tracking against a 16^3 majorant
grid) with the exported extinction as its density, sigma_s = albedo and sigma_a = 1 - albedo as
constant spectra, and the isotropic phase function (Henyey-Greenstein, g = 0); knitrender's
scene must use "phase_function": "isotropic". The integrator is "volpath". pbrt-v4 is a
spectral renderer: with grey albedos (medium and ground) and RGB lights its image is the RGB
renderers' up to noise, since the transport is then the same at every wavelength and the
lights' spectra go back to their RGB through the film. A coloured albedo would make pbrt's
multiply scattered light differ from an RGB product, so bench/peer_scene.json is grey.

Two differences stay and are measured, not hidden (docs/PERFORMANCE.md): pbrt interpolates the
grid trilinearly between voxel centres where knitrender and Mitsuba ("nearest") take each voxel
as constant, and its Russian roulette starts after the first bounce.
"""
import json
import os
import struct

import numpy as np


def read_vol(path):
    """Mitsuba's VOL: 'VOL' 3, encoding 1 (float32), nx ny nz channels, bbox, x fastest."""
    with open(path, "rb") as f:
        head = f.read(48)
        if head[:3] != b"VOL" or head[3] != 3:
            raise ValueError(f"{path}: not a VOL version 3 file")
        enc, nx, ny, nz, ch = struct.unpack("<5i", head[4:24])
        if enc != 1:
            raise ValueError(f"{path}: encoding {enc}, expected 1 (float32)")
        bbox = struct.unpack("<6f", head[24:48])
        data = np.frombuffer(f.read(), dtype="<f4")
    if data.size != nx * ny * nz * ch:
        raise ValueError(f"{path}: {data.size} values, expected {nx}x{ny}x{nz}x{ch}")
    return (nx, ny, nz, ch), np.array(bbox[:3]), np.array(bbox[3:]), data


def constant_spectrum(v):
    # A piecewise-linear spectrum that is v over pbrt's whole visible range.
    return f"[ 300 {v:.9g} 830 {v:.9g} ]"


def write_pbrt_scene(export_dir, out_path, spp, sampler="zsobol", image="pbrt.exr", seed=0):
    """Writes out_path (the scene) and, beside it once, medium.pbrt (the density grid)."""
    d = json.load(open(os.path.join(export_dir, "scene.json")))
    if d.get("phase") != "isotropic":
        raise ValueError("the pbrt-v4 comparison needs \"phase_function\": \"isotropic\" (pbrt's grid media have HG phase functions)")
    albedo = d["medium"]["albedo"]
    if max(albedo) - min(albedo) > 1e-6 or (d["ground"]["enabled"] and max(d["ground"]["albedo"]) - min(d["ground"]["albedo"]) > 1e-6):
        raise ValueError("the pbrt-v4 comparison needs grey albedos (pbrt-v4 is spectral; see this file's docstring)")
    a = albedo[0]
    base = os.path.dirname(os.path.abspath(out_path))
    medium_file = os.path.join(base, "medium.pbrt")
    (nx, ny, nz, ch), lo, hi, sigma = read_vol(os.path.join(export_dir, "sigma_t.vol"))
    if not os.path.exists(medium_file):
        tmp = medium_file + ".tmp"
        with open(tmp, "w") as f:
            f.write('MakeNamedMedium "fibers" "string type" "uniformgrid"\n')
            f.write(f'  "spectrum sigma_a" {constant_spectrum(1 - a)} "spectrum sigma_s" {constant_spectrum(a)}\n')
            f.write('  "float scale" 1 "float g" 0\n')
            f.write(f'  "point3 p0" [ {lo[0]:.9g} {lo[1]:.9g} {lo[2]:.9g} ] "point3 p1" [ {hi[0]:.9g} {hi[1]:.9g} {hi[2]:.9g} ]\n')
            f.write(f'  "integer nx" {nx} "integer ny" {ny} "integer nz" {nz}\n')
            f.write('  "float density" [\n')
            for row in sigma.reshape(-1, nx):
                f.write(" ".join("0" if v == 0 else f"{v:.9g}" for v in row))
                f.write("\n")
            f.write("]\n")
        os.replace(tmp, medium_file)

    cam = d["camera"]
    L = []
    # pbrt's camera space is left-handed: mirroring x makes its image the right-handed one's.
    L.append("Scale -1 1 1")
    p, t, u = cam["position"], cam["target"], cam["up"]
    L.append(f"LookAt {p[0]} {p[1]} {p[2]}  {t[0]} {t[1]} {t[2]}  {u[0]} {u[1]} {u[2]}")
    # pbrt's fov is that of the image's shorter axis; knitrender's is vertical.
    w, h = cam["resolution"]
    fov = cam["fov_deg"]
    if w < h:
        fov = float(np.degrees(2 * np.arctan(np.tan(np.radians(fov) / 2) * w / h)))
    L.append(f'Camera "perspective" "float fov" [ {fov:.9g} ]')
    L.append(f'Sampler "{sampler}" "integer pixelsamples" [ {spp} ] "integer seed" [ {seed} ]')
    L.append(f'Integrator "volpath" "integer maxdepth" [ {d["integrator"]["max_depth"]} ] "bool regularize" false')
    L.append('PixelFilter "box" "float xradius" [ 0.5 ] "float yradius" [ 0.5 ]')
    L.append(f'Film "rgb" "string filename" [ "{image}" ] "integer xresolution" [ {w} ] "integer yresolution" [ {h} ]')
    L.append("WorldBegin")
    for l in d["lights"]:
        if l["type"] == "sun":
            dx, dy, dz = l["direction"]
            e = l["irradiance"]
            # A distant light from `from` toward `to`; its L is the irradiance on a plane facing it.
            L.append(f'LightSource "distant" "point3 from" [ {dx} {dy} {dz} ] "point3 to" [ 0 0 0 ] "rgb L" [ {e[0]} {e[1]} {e[2]} ]')
        elif l["type"] == "environment":
            r = l["radiance"]
            L.append(f'LightSource "infinite" "rgb L" [ {r[0]} {r[1]} {r[2]} ]')
        else:
            c, r = l["position"], l["radiance"]
            L.append("AttributeBegin")
            L.append(f'  AreaLightSource "diffuse" "rgb L" [ {r[0]} {r[1]} {r[2]} ]')
            L.append(f"  Translate {c[0]} {c[1]} {c[2]}")
            L.append(f'  Shape "sphere" "float radius" [ {l["radius_mm"]} ]')
            L.append("AttributeEnd")
    g = d["ground"]
    if g["enabled"]:
        c = (lo + hi) / 2
        s, z = 1000.0, g["height_mm"]
        L.append("AttributeBegin")
        L.append(f'  Material "diffuse" "spectrum reflectance" {constant_spectrum(g["albedo"][0])}')
        L.append(f'  Shape "bilinearmesh" "point3 P" [ {c[0]-s} {c[1]-s} {z} {c[0]+s} {c[1]-s} {z} {c[0]-s} {c[1]+s} {z} {c[0]+s} {c[1]+s} {z} ]')
        L.append("AttributeEnd")
    # The medium inside a box of interface material (no surface, only the boundary of the medium).
    L.append("AttributeBegin")
    L.append(f'  Include "{os.path.basename(medium_file)}"')
    L.append('  MediumInterface "fibers" ""')
    L.append('  Material "interface"')
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    P = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0), (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    idx = [0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4, 1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7]
    L.append('  Shape "trianglemesh" "point3 P" [ ' + " ".join(f"{v:.9g}" for q in P for v in q) + " ]")
    L.append('    "integer indices" [ ' + " ".join(map(str, idx)) + " ]")
    L.append("AttributeEnd")
    with open(out_path, "w") as f:
        f.write("\n".join(L) + "\n")
