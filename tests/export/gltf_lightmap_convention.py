"""A lightmap on a mesh's second UV set, as an engine-neutral glTF writes it, checked on Blender's
own glTF importer with no vdb_bake in the loop (the export itself puts its lightmaps on
TEXCOORD_0 alone, for Godot 4, export/gltf_export.h; this shows Blender reads the texCoord-1
layout too, and how it samples and decodes a lightmap either way): a one-quad .glb written here
by hand (TEXCOORD_0 and TEXCOORD_1 differ by a quarter turn; a KHR_materials_unlit material
whose baseColorTexture has texCoord 1 and points at an embedded 8 x 8 sRGB PNG, baseColorFactor
[1,1,1,1]; an orthographic camera that frames the quad exactly) is imported with
bpy.ops.import_scene.gltf and rendered by Cycles with no lights and no bounces.

Checks, once with a nearest and once with a linear, clamp-to-edge sampler:
- the material's image texture node reads the quad's second UV map (through a UV Map node naming
  it; Blender names the maps UVMap, UVMap.001, ...) and that map holds TEXCOORD_1 (v flipped);
- its interpolation follows the sampler (Closest / Linear) and its extension is EXTEND;
- the image is the embedded PNG, pixel for pixel (8-bit, so exact), decoded as sRGB;
- the unlit material renders as an emission of the texel: at every texel centre (nearest) the
  Cycles pixel equals the texel's sRGB-decoded value within 1e-3 absolute (the render's only
  error is float rounding: 16 samples of one colour, a 0.01 px pixel filter; with the linear
  sampler 0.5 % of the value more); the texel's own 8-bit value read as linear (the decoding
  forgotten) is off by up to 0.29, and the other UV map moves every texel of the asymmetric
  gradient (by up to 0.88).
With the linear sampler the pixel halfway between two texels is also printed against the mean of
the two decoded values and the decoded mean of the two 8-bit values, to show where Blender
filters (informational; measured on 4.5 and 5.3: before decoding, 0.1145 against 0.1181 for
bytes 80 and 110; glTF asks for filtering after decoding, as GPUs do with sRGB textures).

Usage (a bpy venv's python): gltf_lightmap_convention.py OUT_DIR
"""
import json
import math
import os
import struct
import sys
import zlib

import bpy
import numpy as np

N = 8  # texels per side
PX = 9  # render pixels per texel: odd, so a pixel centre sits on each texel centre


def png_rgb8(pixels):
    """pixels: (h, w, 3) uint8, first row at the top -> PNG bytes (colour type 2, no filter)."""
    h, w, _ = pixels.shape
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"sRGB", b"\x00") + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def texels():
    """An asymmetric gradient: red grows to the right, green downwards, blue on one diagonal."""
    t = np.zeros((N, N, 3), np.uint8)
    for y in range(N):
        for x in range(N):
            t[y, x] = (20 + 30 * x, 10 + 33 * y, 240 if x == y else 40)
    return t


def decode(v):
    c = np.asarray(v, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def write_glb(path, image, filter_mode):
    # glTF: the quad in the xy plane facing +z; Blender's importer turns it to face -y.
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    nrm = np.array([[0, 0, 1]] * 4, np.float32)
    # TEXCOORD_1: the image upright on the quad (glTF's uv origin is the image's top-left).
    uv1 = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    # TEXCOORD_0: the same a quarter turn on, so reading the wrong map rotates the image.
    uv0 = np.roll(uv1, 1, axis=0)
    idx = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    chunks, views, accessors = [], [], []

    def add(data, target=None):
        off = sum(len(c) for c in chunks)
        b = data.tobytes() if isinstance(data, np.ndarray) else data
        chunks.append(b + b"\x00" * (-len(b) % 4))
        v = {"buffer": 0, "byteOffset": off, "byteLength": len(b)}
        if target:
            v["target"] = target
        views.append(v)
        return len(views) - 1

    def accessor(arr, kind, ctype, target, minmax=False):
        a = {"bufferView": add(arr, target), "componentType": ctype, "count": len(arr),
             "type": kind}
        if minmax:
            a["min"] = arr.min(axis=0).tolist()
            a["max"] = arr.max(axis=0).tolist()
        accessors.append(a)
        return len(accessors) - 1

    attrs = {"POSITION": accessor(pos, "VEC3", 5126, 34962, True),
             "NORMAL": accessor(nrm, "VEC3", 5126, 34962),
             "TEXCOORD_0": accessor(uv0, "VEC2", 5126, 34962),
             "TEXCOORD_1": accessor(uv1, "VEC2", 5126, 34962)}
    ind = accessor(idx, "SCALAR", 5123, 34963)
    img_view = add(png_rgb8(image))
    f = {"nearest": 9728, "linear": 9729}[filter_mode]
    doc = {
        "asset": {"version": "2.0", "generator": "gltf_lightmap_convention.py"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "quad", "mesh": 0},
                  {"name": "view", "camera": 0, "translation": [0, 0, 5]}],
        "cameras": [{"type": "orthographic",
                     "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 100}}],
        "meshes": [{"name": "quad", "primitives": [
            {"attributes": attrs, "indices": ind, "material": 0}]}],
        "materials": [{"name": "lightmap", "extensions": {"KHR_materials_unlit": {}},
                       "pbrMetallicRoughness": {
                           "baseColorFactor": [1, 1, 1, 1],
                           "baseColorTexture": {"index": 0, "texCoord": 1},
                           "metallicFactor": 0, "roughnessFactor": 1}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": f, "minFilter": f, "wrapS": 33071, "wrapT": 33071}],
        "images": [{"name": "quad_lightmap", "bufferView": img_view, "mimeType": "image/png"}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": sum(len(c) for c in chunks)}],
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(chunks)
    with open(path, "wb") as out:
        out.write(struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(binary)))
        out.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        out.write(struct.pack("<II", len(binary), 0x004E4942) + binary)
    return uv0, uv1


def render(outdir, name):
    scene = bpy.context.scene
    scene.camera = bpy.data.objects["view"]
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 0
    scene.cycles.filter_width = 0.01
    scene.cycles.seed = 1
    scene.render.resolution_x = scene.render.resolution_y = N * PX
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    if scene.world is None:
        scene.world = bpy.data.worlds.new("black")
    scene.world.use_nodes = True
    scene.world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = os.path.join(outdir, name)
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(scene.render.filepath, check_existing=False)
    # Rows from the top, as the PNG's.
    px = np.array(img.pixels[:], np.float64).reshape(N * PX, N * PX, 4)[::-1, :, :3]
    bpy.data.images.remove(img)
    return px


def run(outdir, filter_mode, check):
    image = texels()
    glb = os.path.join(outdir, f"lightmap_{filter_mode}.glb")
    uv0, uv1 = write_glb(glb, image, filter_mode)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=glb)
    print(f"--- {filter_mode} sampler: Blender {bpy.app.version_string}")
    obj = bpy.data.objects["quad"]
    mesh = obj.data
    maps = [u.name for u in mesh.uv_layers]
    print(f"uv maps: {maps}")
    check(len(maps) == 2, f"two uv maps ({maps})")
    # Blender's uv origin is the bottom-left: v = 1 - v_gltf. Loops follow the file's indices.
    loops = [mesh.loops[i].vertex_index for i in range(len(mesh.loops))]
    for k, want in enumerate((uv0, uv1)):
        if k < len(maps):
            got = np.array([mesh.uv_layers[k].data[i].uv[:] for i in range(len(loops))])
            exp = np.array([(want[v][0], 1 - want[v][1]) for v in loops])
            check(np.abs(got - exp).max() < 1e-6, f"uv map {maps[k]} holds TEXCOORD_{k}")
    mat = obj.material_slots[0].material
    nodes = mat.node_tree.nodes
    print("nodes: " + ", ".join(f"{n.bl_idname}({n.name})" for n in nodes))
    for link in mat.node_tree.links:
        print(f"  link {link.from_node.name}.{link.from_socket.name} -> "
              f"{link.to_node.name}.{link.to_socket.name}")
    texs = [n for n in nodes if n.type == "TEX_IMAGE"]
    check(len(texs) == 1, f"one image texture node ({len(texs)})")
    tex = texs[0]
    vec = tex.inputs["Vector"].links
    src = vec[0].from_node if vec else None
    # The importer may put a Mapping node between them (texture transforms); follow it.
    while src is not None and src.type != "UVMAP" and src.inputs and src.inputs[0].links:
        src = src.inputs[0].links[0].from_node
    uvname = src.uv_map if src is not None and src.type == "UVMAP" else None
    check(uvname == maps[1] if len(maps) > 1 else False,
          f"the texture reads uv map {uvname!r} (the second map is {maps[1:2]})")
    want_interp = {"nearest": "Closest", "linear": "Linear"}[filter_mode]
    check(tex.interpolation == want_interp and tex.extension == "EXTEND",
          f"interpolation {tex.interpolation} (want {want_interp}), extension {tex.extension}")
    img = tex.image
    check(img.colorspace_settings.name == "sRGB",
          f"image colour space {img.colorspace_settings.name}")
    w, h = img.size
    pix = np.array(img.pixels[:], np.float64).reshape(h, w, 4)[::-1, :, :3]
    # Blender's float view of an 8-bit sRGB image holds the bytes / 255 (undecoded).
    worst = np.abs(pix * 255 - image).max()
    check((w, h) == (N, N) and worst < 1e-3,
          f"the image is the embedded PNG ({w}x{h}, worst {worst:.3g} of 255)")

    px = render(outdir, f"lightmap_{filter_mode}.exr")
    centres = px[PX // 2::PX, PX // 2::PX]  # (N, N, 3), texel (row from top, column)
    dec = decode(image)
    err = np.abs(centres - dec).max()
    raw = np.abs(centres - image / 255.0).max()
    rot = np.abs(centres - np.rot90(dec, 1)).max()
    print(f"texel centres: worst |Cycles - sRGB-decoded texel| {err:.2e}; against the byte read as "
          f"linear {raw:.3f}; against the image turned a quarter {rot:.3f}")
    # Linear: a hair of the neighbours reaches a texel centre (measured 0.27 % of the value at
    # the corner texel beside a 240 -> 40 step, Blender 4.5 and 5.3), hence 0.5 % there.
    rel = 0.005 if filter_mode == "linear" else 0.0
    err = (np.abs(centres - dec) - rel * dec).max()
    check(err <= 1e-3, f"Cycles at texel centres = sRGB-decoded texels (worst excess {err:.2e}, "
          f"limit 1e-3 + {rel:.1%} of the value)")
    if filter_mode == "linear":
        # Between texel columns 2 and 3 of row 4: pixel x = 3*PX - 0.5 is not a pixel centre, so
        # take the two pixels either side of the boundary.
        y = 4 * PX + PX // 2
        mid = px[y, 3 * PX - 1:3 * PX + 1].mean(axis=0)
        a, b = image[4, 2].astype(float), image[4, 3].astype(float)
        print(f"between texels (4,2) and (4,3): Cycles {np.round(mid, 4)}, mean of decoded "
              f"{np.round((decode(a) + decode(b)) / 2, 4)}, decoded mean of bytes "
              f"{np.round(decode((a + b) / 2), 4)}")
    shader = [n.bl_idname for n in nodes if n.type in ("EMISSION", "BSDF_PRINCIPLED", "BACKGROUND",
                                                        "MIX_SHADER", "BSDF_TRANSPARENT", "GROUP")]
    print(f"shader nodes: {shader}")


def main(outdir):
    os.makedirs(outdir, exist_ok=True)
    failures = []

    def check(ok, what):
        print(("ok: " if ok else "FAIL: ") + what)
        if not ok:
            failures.append(what)
    for mode in ("nearest", "linear"):
        run(outdir, mode, check)
    if failures:
        print(f"gltf_lightmap_convention: {len(failures)} check(s) failed", file=sys.stderr)
        return 1
    print("gltf_lightmap_convention: all checks passed")
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(*argv))
