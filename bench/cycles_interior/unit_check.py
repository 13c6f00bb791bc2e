#!/usr/bin/env python3
"""Check the conventions the benchmark rests on, on a scene whose answer is known.

    ~/.cache/vdb_bake/bpy-venv/bin/python unit_check.py --out DIR [--vdb-bake BIN]

Scene: a 20 x 20 m Lambert floor (Principled, Specular IOR Level 0, albedo 0.5), black world,
seen straight down by a perspective camera from 30 m (the floor fills the 200 x 200 image,
0.1 m per pixel), with
  - a point light of 100 W, radius 0, 2 m above (-5, 0)
  - a spot light of 100 W, radius 0, 2 m above (+5, 0), pointing down, spot_size 120 deg, blend 0.3
  - an emission quad (2 x 2 m, strength 5, white) at (0, 6), 1 cm above the floor, facing up.
Expected, if Cycles' EXR is linear radiance and a Blender point light of P W has intensity P/4pi
W/sr:  floor radiance  L = albedo/pi * P/(4 pi) * h / d^3,  0.3166 under the point light; the quad
reads 5.0. The spot's falloff f(alpha) is measured as L_spot / L_point at the same offset (the
geometry is the same; the point light's analytic spill onto the spot's side is subtracted), and compared with Cycles' smoothstep and glTF's t^2 on the exported cones.
The same scene is exported with the glTF exporter (SPEC mode) and, with --vdb-bake, rendered by
vdb_bake (path mode) for the same numbers. Writes DIR/unit_check.json.
"""
import argparse
import json
import math
import os
import subprocess
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from build_room import emission, principled, setup_cycles  # noqa: E402 (the same scene helpers)

H = 2.0      # light height
P = 100.0    # W
ALB = 0.5
N = 200


def args_():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "unit_check"))
    ap.add_argument("--samples", type=int, default=256)
    ap.add_argument("--vdb-bake", default=None)
    return ap.parse_args(argv)


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    m = principled("Floor", (ALB, ALB, ALB), roughness=1.0)
    m.node_tree.nodes["Principled BSDF"].inputs["Specular IOR Level"].default_value = 0.0
    bpy.ops.mesh.primitive_plane_add(size=20.0)
    bpy.context.active_object.data.materials.append(m)
    bpy.context.active_object.name = "Floor"

    e = emission("Emit", (1, 1, 1), 5.0)
    bpy.ops.mesh.primitive_plane_add(size=2.0, location=(0, 6, 0.01))
    bpy.context.active_object.data.materials.append(e)
    bpy.context.active_object.name = "Quad"

    pl = bpy.data.lights.new("Point", "POINT")
    pl.energy = P
    pl.shadow_soft_size = 0
    po = bpy.data.objects.new("Point", pl)
    po.location = (-5, 0, H)
    sc.collection.objects.link(po)
    sl = bpy.data.lights.new("Spot", "SPOT")
    sl.energy = P
    sl.shadow_soft_size = 0
    sl.spot_size = math.radians(120)
    sl.spot_blend = 0.3
    so = bpy.data.objects.new("Spot", sl)
    so.location = (5, 0, H)  # default orientation points down -Z
    sc.collection.objects.link(so)

    cd = bpy.data.cameras.new("TopCam")
    cd.sensor_fit = "VERTICAL"
    cd.angle_y = 2 * math.atan(10.0 / 30.0)
    co = bpy.data.objects.new("TopCam", cd)
    co.location = (0, 0, 30)
    sc.collection.objects.link(co)
    sc.camera = co
    w = bpy.data.worlds.new("Black")
    w.use_nodes = True
    w.node_tree.nodes["Background"].inputs["Strength"].default_value = 0
    sc.world = w
    return sc, sl


def main():
    a = args_()
    os.makedirs(a.out, exist_ok=True)
    sc, sl = build()

    class S:  # the benchmark's Cycles settings
        samples, width, height, time_limit, threads, seed = a.samples, N, N, 0.0, 0, 0
    setup_cycles(sc, S)
    glb = os.path.join(a.out, "unit.glb")
    bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_lights=True, export_cameras=True)
    exr = os.path.join(a.out, "unit_cycles.exr")
    sc.render.filepath = exr
    bpy.ops.render.render(write_still=True)

    img = bpy.data.images.load(exr)
    cyc = np.array(img.pixels[:], dtype=np.float64).reshape(N, N, 4)[::-1, :, :3]  # top row first
    res = {"cycles": analyse(cyc, sl)}
    if a.vdb_bake:
        vexr = os.path.join(a.out, "unit_vdb.exr")
        subprocess.run(["nice", "-n", "10", a.vdb_bake, "render", glb, "--mode", "path", "--spp", "256",
                        "--width", str(N), "--height", str(N), "-o", vexr], check=True)
        vi = bpy.data.images.load(vexr)
        vdb = np.array(vi.pixels[:], dtype=np.float64).reshape(N, N, 4)[::-1, :, :3]
        res["vdb_bake"] = analyse(vdb, sl)
    with open(os.path.join(a.out, "unit_check.json"), "w") as f:
        json.dump(res, f, indent=2)
    print(json.dumps(res, indent=2))


def analyse(img, sl):
    y = img.mean(axis=2)
    xs = -10 + (np.arange(N) + 0.5) * 0.1          # column -> world x
    ys = 10 - (np.arange(N) + 0.5) * 0.1           # row -> world y
    X, Y = np.meshgrid(xs, ys)

    def expect_point(cx):
        d = np.sqrt((X - cx) ** 2 + Y ** 2 + H ** 2)
        return ALB / math.pi * P / (4 * math.pi) * H / d ** 3

    ep = expect_point(-5.0)
    win = (np.abs(X + 5) < 0.5) & (np.abs(Y) < 0.5)
    out = {"point_patch_measured": float(y[win].mean()), "point_patch_expected": float(ep[win].mean())}
    out["point_ratio_measured_over_expected"] = out["point_patch_measured"] / out["point_patch_expected"]
    winq = (np.abs(X) < 0.8) & (np.abs(Y - 6) < 0.8)
    out["emission_quad_measured"] = float(y[winq].mean())
    out["emission_quad_expected"] = 5.0
    # spot falloff along +x and -x and +-y rows around the spot: f = L_spot(r) / L_point(r)
    outer = sl.spot_size / 2
    inner = outer * (1 - sl.spot_blend)          # what the glTF exporter writes
    prof = []
    for r in np.arange(0.05, 3.6, 0.2):
        ring_s = (np.abs(np.hypot(X - 5, Y) - r) < 0.05)
        ring_p = (np.abs(np.hypot(X + 5, Y) - r) < 0.05)
        if not ring_s.any():
            continue
        # minus the point light's own spill onto the spot's ring (10 m away, ~1-6 %)
        f = (y[ring_s].mean() - ep[ring_s].mean()) / y[ring_p].mean()
        alpha = math.atan2(r, H)
        c, co, ci = math.cos(alpha), math.cos(outer), math.cos(inner)
        t = min(max((c - co) / (ci - co), 0), 1)
        # Cycles: smoothstep(0, spot_smooth, cos a - cos outer), spot_smooth = (1 - cos outer) * blend
        sm = (1 - co) * sl.spot_blend
        u = min(max((c - co) / sm, 0), 1)
        prof.append({"alpha_deg": round(math.degrees(alpha), 2), "measured": round(float(f), 4),
                     "gltf_t2": round(t * t, 4), "cycles_smoothstep": round(u * u * (3 - 2 * u), 4)})
    out["spot_falloff"] = prof
    out["spot_on_axis_ratio_to_point"] = prof[0]["measured"]
    return out


if __name__ == "__main__":
    main()
