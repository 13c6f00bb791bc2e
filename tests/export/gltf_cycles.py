"""The glTF of `vdb_bake export` brought back by Blender's own glTF importer and rendered by
Cycles with nothing but what the file holds (no lights, no bounces: the importer turns
KHR_materials_unlit into an emission of base colour x COLOR_0, and the emitters' emission into
their Principled emission), against `vdb_bake render --mode direct` of the same bake and camera.

Checks: the mesh arrives with a face-corner colour attribute whose values are the file's COLOR_0
(read here from the .glb's own buffers); the camera arrives; then the Cycles frame, scaled by
1 / vdb_bake_light_scale (the file's asset extras: COLOR_0 = light x scale), has each region
mean of a 4 x 4 grid within 5 % of vdb_bake's direct view (issue #32's bound) and its mean within
3 %. What differs between the two by design: vdb_bake's direct view reads the nearest voxel per
pixel, the glTF's colours interpolate the trilinear light at refined corners, and Blender keeps
COLOR_0 as 8-bit sRGB (BYTE_COLOR: a step of ~1 % of the value at mid-grey, ~4 % at 1 % of the
brightest corner); the texture is sampled closest-texel by both (the file's sampler says so).
The regions' light is averaged over ~400 pixels, so the interpolation and the quantisation both
average out well under 5 % (measured: worst region 2.0 %, 2026-12-25); an error in the
convention (the albedo missing, the scale applied twice, a side picked wrong, a camera off, the
texture's v flipped or filtered) moves regions by more (a linear-filtered texture: 4.9 %).

Usage (the bpy venv's python): gltf_cycles.py LIT.glb DIRECT.exr OUT_DIR CAMERA_NAME [PICTURE.png]
PICTURE.png: also write the two frames side by side (Cycles left, direct view right) as sRGB
(the USER_GUIDE picture: make_gltf_export.sh VDB_BAKE WORK 384 256, then this with the PNG).
"""
import json
import math
import struct
import sys

import bpy
import numpy as np


def read_glb(path):
    data = open(path, "rb").read()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    binary = data[20 + length + 8:]
    return doc, binary


def color0(doc, binary):
    """Every primitive's COLOR_0 per index (as corners: 3 per triangle), in file order."""
    out = []
    for prim in doc["meshes"][0]["primitives"]:
        def view(accessor_index, comps, dtype):
            a = doc["accessors"][accessor_index]
            v = doc["bufferViews"][a["bufferView"]]
            start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
            return np.frombuffer(binary, dtype, a["count"] * comps, start).reshape(-1, comps)
        colors = view(prim["attributes"]["COLOR_0"], 3, np.float32)
        indices = view(prim["indices"], 1, np.uint32)[:, 0]
        out.append(colors[indices])
    return np.concatenate(out)


def srgb(x):
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def luminance(path):
    img = bpy.data.images.load(path)
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float64).reshape(h, w, 4)
    bpy.data.images.remove(img)
    return px[:, :, 0] * 0.2126 + px[:, :, 1] * 0.7152 + px[:, :, 2] * 0.0722


def side_by_side(left, right, path):
    """The two linear frames as one sRGB PNG, both scaled so the right one's 99.5th percentile
    is white, 6 white pixels between them."""
    def rgb(p):
        img = bpy.data.images.load(p)
        w, h = img.size
        a = np.array(img.pixels[:], dtype=np.float64).reshape(h, w, 4)[:, :, :3]
        bpy.data.images.remove(img)
        return a
    a, b = rgb(left), rgb(right)
    s = np.percentile(b, 99.5)
    h = a.shape[0]
    x = np.concatenate([srgb(a / s), np.ones((h, 6, 3)), srgb(b / s)], axis=1)
    w = x.shape[1]
    img = bpy.data.images.new("side_by_side", w, h)
    img.pixels = np.concatenate([x, np.ones((h, w, 1))], axis=2).ravel()
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()


def main(glb, direct, outdir, camera_name, picture=None):
    failures = []

    def check(ok, what):
        print(("ok: " if ok else "FAIL: ") + what)
        if not ok:
            failures.append(what)

    doc, binary = read_glb(glb)
    scale = doc["asset"]["extras"]["vdb_bake_light_scale"]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=glb)
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    check(len(meshes) == 1, f"one mesh object ({[o.name for o in meshes]})")
    mesh = meshes[0].data
    attrs = mesh.color_attributes
    check(len(attrs) == 1 and attrs[0].domain == "CORNER",
          f"a face-corner colour attribute ({[(a.name, a.domain, a.data_type) for a in attrs]})")
    # Blender's corners follow the file's primitives and indices (one polygon per triangle).
    want = color0(doc, binary)
    got = np.array([c.color[:3] for c in attrs[0].data], dtype=np.float64)
    if attrs[0].data_type == "BYTE_COLOR":
        # Stored as 8-bit sRGB: compare in sRGB, half a step and float rounding.
        err = np.abs(srgb(got) - srgb(want)).max() if len(got) == len(want) else math.inf
        check(err <= 0.5 / 255 + 1e-4, f"colours are COLOR_0 to 8-bit sRGB ({len(got)} corners, "
              f"worst {err * 255:.2f} steps)")
    else:
        err = np.abs(got - want).max() if len(got) == len(want) else math.inf
        check(err <= 1e-6, f"colours are COLOR_0 ({len(got)} corners, worst {err:.3g})")

    cams = [o for o in bpy.data.objects if o.type == "CAMERA"]
    check(any(o.name == camera_name for o in cams), f"camera {camera_name} ({[o.name for o in cams]})")
    scene = bpy.context.scene
    scene.camera = next((o for o in cams if o.name == camera_name), cams[0] if cams else None)

    # Radiance in W/(sr m^2): every emission divided by the file's light scale.
    for mat in bpy.data.materials:
        if not mat.node_tree:
            continue
        for node in mat.node_tree.nodes:
            if node.type == "EMISSION":
                node.inputs["Strength"].default_value /= scale
            elif node.type == "BSDF_PRINCIPLED":
                node.inputs["Emission Strength"].default_value /= scale

    w, h = bpy.data.images.load(direct).size
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 32
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0
    scene.cycles.seed = 1
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    if scene.world is None:
        scene.world = bpy.data.worlds.new("black")
    scene.world.use_nodes = True
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = 0.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    out = f"{outdir}/cycles_lit.exr"
    scene.render.filepath = out
    bpy.ops.render.render(write_still=True)

    lc, lo = luminance(out), luminance(direct)
    check(lc.shape == lo.shape, f"image sizes {lc.shape} {lo.shape}")
    mean_c, mean_o = lc.mean(), lo.mean()
    check(abs(mean_c / mean_o - 1) <= 0.03,
          f"mean luminance Cycles {mean_c:.5g}, vdb_bake direct {mean_o:.5g} (ratio "
          f"{mean_c / mean_o:.4f}, limit 3 %)")
    worst = 0.0
    rows = []
    for ry in range(4):
        row = []
        for rx in range(4):
            sl = np.s_[ry * h // 4:(ry + 1) * h // 4, rx * w // 4:(rx + 1) * w // 4]
            r = lc[sl].mean() / lo[sl].mean() if lo[sl].mean() > 0 else math.inf
            row.append(r)
            worst = max(worst, abs(r - 1))
        rows.append(row)
    for row in reversed(rows):  # Blender's pixels start at the bottom row
        print("region ratios Cycles / direct: " + " ".join(f"{r:.3f}" for r in row))
    check(worst <= 0.05, f"worst region |ratio - 1| = {worst:.4f} (limit 0.05)")
    if picture:
        side_by_side(out, direct, picture)
    if failures:
        print(f"gltf_cycles: {len(failures)} check(s) failed", file=sys.stderr)
        return 1
    print("gltf_cycles: all checks passed")
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(*argv))
