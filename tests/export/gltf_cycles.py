"""The glTF of `vdb_bake export` brought back by Blender's own glTF importer and rendered by
Cycles with nothing but what the file holds (no lights, no bounces: the importer turns
KHR_materials_unlit into an emission of base colour x COLOR_0, or of its base colour texture,
and the emitters' emission into their Principled emission), against `vdb_bake render --mode
direct` of the same bake and camera.

The file's meshes are of two kinds, and every one is checked. A COLOR_0 mesh (the lit mesh:
every triangle of a mesh without a second UV set, and every emitter) arrives with a face-corner
colour attribute whose values are the file's COLOR_0 (read here from the .glb's own buffers). A
lightmapped mesh (one per scene object with a second UV set, named after it) is told from the
COLOR_0 ones by having no COLOR_0 and a base colour texture, and checked against the file's
convention: its primitives have POSITION, NORMAL and TEXCOORD_0 only, TEXCOORD_0 holding the
source's lightmap UVs (its TEXCOORD_1; compared triangle by triangle with --source), its
material is KHR_materials_unlit with baseColorFactor 1 and a baseColorTexture on texCoord 0 (one
8-bit RGB PNG per object, a linear, clamp-to-edge sampler; LIGHTMAP_SET below names the UV set
in one place); and against what Blender made of it: no colour attribute, its UV map holding
TEXCOORD_0, the material's one image texture reading that map (gltf_lightmap_convention.py shows
the importer also reads a texCoord 1 right, through a UV Map node), Linear and EXTEND, feeding
the Emission colour directly (a factor other than 1 would put a multiply between them), its
image sRGB and equal, byte for byte, to the file's PNG decoded here. --lightmapped names the
objects that must be lightmapped (default: none, the plain export) and all the others must be
in the COLOR_0 mesh.

Then the camera arrives, and the Cycles frame, scaled by 1 / vdb_bake_light_scale (the file's
asset extras: COLOR_0 and the lightmaps' texels = light x scale), has each region mean of a
4 x 4 grid within 5 % of vdb_bake's direct view (issue #32's bound) and its mean within 3 %.
What differs between the two by design: vdb_bake's direct view reads the nearest voxel per
pixel, the glTF's colours interpolate the trilinear light at refined corners, and Blender keeps
COLOR_0 as 8-bit sRGB (BYTE_COLOR: a step of ~1 % of the value at mid-grey, ~4 % at 1 % of the
brightest corner); the texture is sampled closest-texel by both (the file's sampler says so). A
lightmap holds the light x albedo at its texels' centres, 8-bit sRGB, filtered bilinearly by
Cycles before the sRGB decoding (gltf_lightmap_convention.py: the mean of two bytes, not of two
decoded values; a few % between texels that differ by 30 %, nothing between equal ones), and a
textured surface's albedo is averaged over a texel (the floor's checker edges soften over one
texel). The regions' light is averaged over ~400 pixels, so the interpolation and the
quantisation both average out well under 5 % (measured 2026-12-25, worst region: colours 2.0 %;
the lightmap room at the default lightmap size, half a voxel per texel, 1.1 %, and at
--lightmap-size 128 2.1 %, 64 6.0 %, 32 11 %: the checker floor's edges, blurred by the texels and
darkened by the filtering before decoding); an error in the convention (the albedo missing, the
scale applied twice, a side picked wrong, a camera off, the texture's v flipped or filtered, a
lightmap read through the wrong UV map) moves regions by more (a linear-filtered texture: 4.9 %;
on a Python-made lightmap file, the lightmap's v flipped: 110 %, the floor's texture left out of
its lightmap: 357 %).

Usage (the bpy venv's python):
    gltf_cycles.py LIT.glb DIRECT.exr OUT_DIR CAMERA_NAME [PICTURE.png] [--lightmapped A,B,...]
                   [--source SCENE.glb]
writes OUT_DIR/cycles_<LIT>.exr. PICTURE.png: also write the two frames side by side (Cycles
left, direct view right) as sRGB (the USER_GUIDE picture: make_gltf_export.sh VDB_BAKE WORK 384
256, then this with the PNG).
"""
import argparse
import json
import math
import os
import struct
import sys
import zlib

import bpy
import numpy as np


def read_glb(path):
    data = open(path, "rb").read()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    binary = data[20 + length + 8:]
    return doc, binary


def accessor(doc, binary, index):
    """An accessor's elements as an (count, components) array (tightly packed views only)."""
    a = doc["accessors"][index]
    v = doc["bufferViews"][a["bufferView"]]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
    dtype = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}[a["componentType"]]
    assert v.get("byteStride", 0) in (0, comps * np.dtype(dtype).itemsize), v
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    return np.frombuffer(binary, dtype, a["count"] * comps, start).reshape(-1, comps)


def corners(doc, binary, mesh_index, attribute):
    """An attribute of every primitive of a mesh per index (as corners: 3 per triangle), in file
    order: Blender's corners follow the file's primitives and indices (one polygon per
    triangle)."""
    out = []
    for prim in doc["meshes"][mesh_index]["primitives"]:
        values = accessor(doc, binary, prim["attributes"][attribute])
        out.append(values[accessor(doc, binary, prim["indices"])[:, 0]])
    return np.concatenate(out)


def decode_png(data):
    """An 8-bit RGB or RGBA PNG (non-interlaced) as (rows from the top, columns, channels) uint8
    and its IHDR (width, height, bit depth, colour type, interlace); the file's own bytes,
    decoded without Blender."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, ihdr = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack_from(">I4s", data, pos)
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            ihdr = (w, h, depth, ctype, interlace)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, ctype, interlace = ihdr
    assert depth == 8 and ctype in (2, 6) and interlace == 0, ihdr
    ch = 3 if ctype == 2 else 4
    raw = zlib.decompress(idat)
    stride = w * ch
    out = np.zeros((h, stride), np.int32)
    prev = np.zeros(stride, np.int32)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        cur = np.zeros(stride, np.int32)
        for x in range(stride):
            a = cur[x - ch] if x >= ch else 0
            b = prev[x]
            c = prev[x - ch] if x >= ch else 0
            if f == 0:
                pred = 0
            elif f == 1:
                pred = a
            elif f == 2:
                pred = b
            elif f == 3:
                pred = (a + b) // 2
            else:  # Paeth
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (line[x] + pred) & 0xFF
        out[y] = prev = cur
    return out.reshape(h, w, ch).astype(np.uint8), ihdr


def lightmap_image(doc, binary, material):
    """The decoded PNG of a lightmap material's baseColorTexture and its sampler."""
    tex = doc["textures"][material["pbrMetallicRoughness"]["baseColorTexture"]["index"]]
    image = doc["images"][tex["source"]]
    v = doc["bufferViews"][image["bufferView"]]
    start = v.get("byteOffset", 0)
    return (tex["source"], image, decode_png(binary[start:start + v["byteLength"]]),
            doc["samplers"][tex["sampler"]] if "sampler" in tex else {})


# The UV set a lightmap is on in the export: TEXCOORD_0, holding the source's lightmap UVs (its
# TEXCOORD_1), alone, since Godot 4's importer samples a base colour texture with TEXCOORD_0
# whatever its texCoord says (export/gltf_export.h). Blender reads texCoord 1 as well
# (gltf_lightmap_convention.py), so 1 here checks that layout.
LIGHTMAP_SET = 0


def is_lightmapped(doc, prim):
    """No COLOR_0 and a base colour texture: a lightmap (check_lightmap says if it is one by the
    convention)."""
    tex = (doc["materials"][prim["material"]].get("pbrMetallicRoughness", {})
           .get("baseColorTexture") if "material" in prim else None)
    return "COLOR_0" not in prim["attributes"] and tex is not None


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


def check_color0(doc, binary, node, obj, check):
    """A COLOR_0 mesh: one face-corner colour attribute holding the file's COLOR_0."""
    attrs = obj.data.color_attributes
    check(len(attrs) == 1 and attrs[0].domain == "CORNER",
          f"{node['name']}: a face-corner colour attribute "
          f"({[(a.name, a.domain, a.data_type) for a in attrs]})")
    if not attrs:
        return
    want = corners(doc, binary, node["mesh"], "COLOR_0")[:, :3]
    got = np.array([c.color[:3] for c in attrs[0].data], dtype=np.float64)
    if attrs[0].data_type == "BYTE_COLOR":
        # Stored as 8-bit sRGB: compare in sRGB, half a step and float rounding.
        err = np.abs(srgb(got) - srgb(want)).max() if len(got) == len(want) else math.inf
        check(err <= 0.5 / 255 + 1e-4, f"{node['name']}: colours are COLOR_0 to 8-bit sRGB "
              f"({len(got)} corners, worst {err * 255:.2f} steps)")
    else:
        err = np.abs(got - want).max() if len(got) == len(want) else math.inf
        check(err <= 1e-6, f"{node['name']}: colours are COLOR_0 ({len(got)} corners, "
              f"worst {err:.3g})")


def source_lightmap_uvs(source, name):
    """The source scene's lightmap UVs (TEXCOORD_1) of object @p name, per triangle: a dict from
    the triangle's sorted corner positions (rounded to 1e-5) to {position: uv}."""
    doc, binary = source
    node = next((n for n in doc["nodes"] if n.get("name") == name and "mesh" in n), None)
    out = {}
    if node is None:
        return out
    for prim in doc["meshes"][node["mesh"]]["primitives"]:
        if "TEXCOORD_1" not in prim["attributes"]:
            continue
        pos = accessor(doc, binary, prim["attributes"]["POSITION"])
        uv = accessor(doc, binary, prim["attributes"]["TEXCOORD_1"])
        for tri in accessor(doc, binary, prim["indices"])[:, 0].reshape(-1, 3):
            keys = [tuple(np.round(pos[i], 5)) for i in tri]
            out[tuple(sorted(keys))] = {k: uv[i] for k, i in zip(keys, tri)}
    return out


def check_lightmap(doc, binary, node, obj, check, source=None):
    """A lightmapped mesh: the file's convention, then what Blender's importer made of it; with
    the source scene (read_glb), also that its UVs are the source's lightmap UVs."""
    name = node["name"]
    prims = doc["meshes"][node["mesh"]]["primitives"]
    uv_sets = [f"TEXCOORD_{k}" for k in range(LIGHTMAP_SET + 1)]
    images = set()
    for k, prim in enumerate(prims):
        mat = doc["materials"][prim["material"]]
        pbr = mat.get("pbrMetallicRoughness", {})
        image_index, image, (pixels, ihdr), sampler = lightmap_image(doc, binary, mat)
        images.add(image_index)
        check(set(prim["attributes"]) == {"POSITION", "NORMAL", *uv_sets}
              and pbr["baseColorTexture"].get("texCoord", 0) == LIGHTMAP_SET
              and "KHR_materials_unlit" in mat.get("extensions", {})
              and pbr.get("baseColorFactor", [1, 1, 1, 1]) == [1, 1, 1, 1],
              f"{name} primitive {k}: attributes {sorted(prim['attributes'])} (want POSITION, "
              f"NORMAL, {', '.join(uv_sets)}), texture on texCoord "
              f"{pbr['baseColorTexture'].get('texCoord', 0)} (want {LIGHTMAP_SET}), material "
              f"{mat.get('name')!r} unlit ({'KHR_materials_unlit' in mat.get('extensions', {})}) "
              f"with baseColorFactor {pbr.get('baseColorFactor', '(default 1)')}")
        check(image.get("mimeType") == "image/png" and ihdr[3] == 2
              and sampler.get("magFilter") == 9729
              and sampler.get("wrapS") == 33071 and sampler.get("wrapT") == 33071,
              f"{name} primitive {k}: image {image_index} {image.get('mimeType')} {ihdr[0]}x{ihdr[1]} "
              f"8-bit colour type {ihdr[3]} (2: RGB); sampler {sampler}")
    check(len(images) == 1, f"{name}: one lightmap image for the object ({sorted(images)})")
    if source is not None:
        # Node transforms are not applied: both files place the objects' vertices in the world
        # (Blender's exporter bakes them in; vdb_bake's nodes are metres, as the room is).
        want = source_lightmap_uvs(source, name)
        pos = corners(doc, binary, node["mesh"], "POSITION")
        uv = corners(doc, binary, node["mesh"], f"TEXCOORD_{LIGHTMAP_SET}")
        err, missing = 0.0, 0
        for t in range(len(pos) // 3):
            keys = [tuple(np.round(pos[3 * t + c], 5)) for c in range(3)]
            tri = want.get(tuple(sorted(keys)))
            if tri is None:
                missing += 1
                continue
            for c in range(3):
                err = max(err, float(np.abs(uv[3 * t + c] - tri[keys[c]]).max()))
        check(want and missing == 0 and err <= 1e-6,
              f"{name}: TEXCOORD_{LIGHTMAP_SET} is the source's lightmap UVs ({len(pos) // 3} "
              f"triangles, {missing} not in the source's {len(want)}, worst {err:.3g})")

    mesh = obj.data
    check(len(mesh.color_attributes) == 0,
          f"{name}: no colour attribute ({[a.name for a in mesh.color_attributes]})")
    maps = [u.name for u in mesh.uv_layers]
    check(len(maps) == len(uv_sets), f"{name}: {len(uv_sets)} UV map(s) ({maps})")
    for k, attr in enumerate(uv_sets):
        if k >= len(maps):
            continue
        want = corners(doc, binary, node["mesh"], attr).astype(np.float64)
        want[:, 1] = 1.0 - want[:, 1]  # Blender's v runs up, glTF's down
        got = np.array([d.uv[:] for d in mesh.uv_layers[k].data], dtype=np.float64)
        err = np.abs(got - want).max() if got.shape == want.shape else math.inf
        check(err <= 1e-6, f"{name}: UV map {maps[k]} holds {attr} (worst {err:.3g})")
    for slot in obj.material_slots:
        m = slot.material
        nodes = m.node_tree.nodes if m and m.node_tree else []
        texs = [n for n in nodes if n.type == "TEX_IMAGE"]
        if len(texs) != 1:
            check(False, f"{name}: material {m.name if m else None} has one image texture "
                  f"({len(texs)})")
            continue
        tex = texs[0]
        src = tex.inputs["Vector"].links[0].from_node if tex.inputs["Vector"].links else None
        while src is not None and src.type != "UVMAP" and src.inputs and src.inputs[0].links:
            src = src.inputs[0].links[0].from_node  # through a Mapping node, if any
        uv = src.uv_map if src is not None and src.type == "UVMAP" else None
        if src is None:  # an unlinked vector reads the active render map
            uv = next((u.name for u in mesh.uv_layers if u.active_render), None)
        want = maps[LIGHTMAP_SET] if len(maps) > LIGHTMAP_SET else None
        check(want is not None and uv == want,
              f"{name}: material {m.name} samples UV map {uv!r} (want {want!r}, map "
              f"{LIGHTMAP_SET} of {maps})")
        emission = [n for n in nodes if n.type == "EMISSION"]
        fed = bool(emission) and any(link.from_node == tex for e in emission
                                     for link in e.inputs["Color"].links)
        check(fed and tex.interpolation == "Linear" and tex.extension == "EXTEND",
              f"{name}: the texture feeds the Emission colour directly ({fed}), "
              f"{tex.interpolation}, {tex.extension}")
        # The image's pixels against the file's PNG (Blender's float view of an 8-bit sRGB
        # image is the bytes / 255, rows from the bottom).
        file_mat = next((doc["materials"][p["material"]] for p in prims
                         if m.name.split(".")[0] == doc["materials"][p["material"]].get("name")),
                        doc["materials"][prims[0]["material"]])
        _, _, (pixels, _), _ = lightmap_image(doc, binary, file_mat)
        img = tex.image
        w, h = img.size
        got = np.array(img.pixels[:], np.float64).reshape(h, w, 4)[::-1, :, :3] * 255.0
        same = got.shape[:2] == pixels.shape[:2]
        err = np.abs(got - pixels[:, :, :3]).max() if same else math.inf
        check(img.colorspace_settings.name == "sRGB" and err < 0.01,
              f"{name}: Blender's image is the file's PNG ({w}x{h}, "
              f"{img.colorspace_settings.name}, worst {err:.3g} of 255)")


def main(glb, direct, outdir, camera_name, picture=None, lightmapped=(), source=None):
    failures = []

    def check(ok, what):
        print(("ok: " if ok else "FAIL: ") + what)
        if not ok:
            failures.append(what)

    doc, binary = read_glb(glb)
    scale = doc["asset"]["extras"]["vdb_bake_light_scale"]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=glb)
    nodes = [n for n in doc["nodes"] if "mesh" in n]
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    check(len(meshes) == len(nodes), f"one mesh object per mesh node ({len(nodes)}: "
          f"{sorted(o.name for o in meshes)})")
    kinds = {}
    for node in nodes:
        prims = doc["meshes"][node["mesh"]]["primitives"]
        lm = [is_lightmapped(doc, p) for p in prims]
        colors = ["COLOR_0" in p["attributes"] for p in prims]
        kind = "lightmap" if all(lm) else "color" if all(colors) and not any(lm) else "mixed"
        kinds[node["name"]] = kind
        check(kind != "mixed", f"{node['name']}: every primitive a lightmap ({sum(lm)}) or "
              f"COLOR_0 ({sum(colors)}) of {len(prims)}, not both")
        obj = bpy.data.objects.get(node["name"])
        if obj is None or obj.type != "MESH":
            check(False, f"{node['name']}: imported as a mesh object of that name")
        elif kind == "color":
            check_color0(doc, binary, node, obj, check)
        elif kind == "lightmap":
            check_lightmap(doc, binary, node, obj, check,
                           read_glb(source) if source else None)
    got = sorted(n for n, k in kinds.items() if k == "lightmap")
    check(got == sorted(lightmapped), f"lightmapped objects {got} (want {sorted(lightmapped)}); "
          f"COLOR_0 meshes {sorted(n for n, k in kinds.items() if k == 'color')}")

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
    out = os.path.join(outdir, f"cycles_{os.path.splitext(os.path.basename(glb))[0]}.exr")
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
    ap = argparse.ArgumentParser()
    for a in ("glb", "direct", "outdir", "camera"):
        ap.add_argument(a)
    ap.add_argument("picture", nargs="?")
    ap.add_argument("--lightmapped", default="",
                    help="comma-separated objects that must be lightmapped (default: none)")
    ap.add_argument("--source", help="the exported scene (.glb): lightmap UVs compared with its "
                    "TEXCOORD_1")
    args = ap.parse_args(argv)
    sys.exit(main(args.glb, args.direct, args.outdir, args.camera, args.picture,
                  [n for n in args.lightmapped.split(",") if n], args.source))
