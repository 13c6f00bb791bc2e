"""The Blender round trip of issue #19, measured: a scene built in bpy goes out through Blender's
own glTF exporter, vdb_bake renders the .glb from the file's camera and lights, Cycles renders
the same scene, and the two images are compared.

Usage (the bpy venv's python, scripts/install-bpy.sh):
    gltf_roundtrip.py build OUTDIR [--samples N] [--size W H] [--lightmap-uv]
        builds the scene, writes OUTDIR/room.glb and OUTDIR/cycles.exr (linear radiance)
    gltf_roundtrip.py compare CYCLES.exr VDB_BAKE.exr [--mean-tol T] [--region-tol R]
        mean luminance within T (relative) and every region mean of a 4 x 4 grid within R

The scene (metres, Blender's Z up): a closed 4 x 4 x 2.8 m room with a window in the -y wall, a
sun shining through the window onto the floor, a point light under the ceiling, a spot aimed at
the +x wall, a checker-textured floor and a camera looking at the window wall. Every material is
a Principled BSDF with no specular (IOR level 0, roughness 1): a Lambertian diffuse surface, the
only material vdb_bake models. The glb carries lights (KHR_lights_punctual), the camera and the
embedded texture; nothing else is passed to vdb_bake.

--lightmap-uv (for the lightmap export, tests/export/make_gltf_export.sh): SOME objects get a
second UV map, "lightmap", unwrapped by Blender's Smart UV Project with a 5 % island margin (what
an artist makes a lightmap with; Lightmap Pack's margin is at most 1 % of the map, under a texel
of a small lightmap), which Blender's exporter writes as TEXCOORD_1 (it writes every UV map, in
order; the textures keep reading the first, the active render map). Those are the floor (the
checker texture: the export must premultiply the lightmap by it), the ceiling, the back and the
red wall, and two objects only this option adds: a 5-faced box on the floor (several islands in
one map) and a small emissive panel on the left wall (black base colour; it has the second map
but an emitter stays on the export's COLOR_0 path). The left wall and the window wall have one
UV map or none: COLOR_0 too. Objects with no UV map of their own get a unit square per face as
their first map, so the lightmap is the second. Without the option the file is byte-identical
to the one built before the option existed.
"""
import argparse
import json
import math
import os
import struct
import sys

import bpy


def lambert(name, color, texture=None, emission=None):
    """emission: (r, g, b, strength), Blender's radiance colour x strength W/(sr m^2)."""
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*color, 1.0)
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Specular IOR Level"].default_value = 0.0
    if emission is not None:
        p.inputs["Emission Color"].default_value = (*emission[:3], 1.0)
        p.inputs["Emission Strength"].default_value = emission[3]
    if texture is not None:
        t = m.node_tree.nodes.new("ShaderNodeTexImage")
        t.image = texture
        t.interpolation = "Closest"
        m.node_tree.links.new(t.outputs["Color"], p.inputs["Base Color"])
    return m


def checker(path, n, size, a, b):
    """An n x n checker PNG of size x size pixels, colours a and b (sRGB values), loaded."""
    img = bpy.data.images.new(os.path.basename(path), size, size, alpha=False)
    px = []
    cell = size // n
    for y in range(size):
        for x in range(size):
            c = a if ((x // cell) + (y // cell)) % 2 == 0 else b
            px.extend((c[0], c[1], c[2], 1.0))
    img.pixels = px
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)
    img = bpy.data.images.load(path)
    img.colorspace_settings.name = "sRGB"
    return img


def quad(name, corners, material, uv=False):
    """A one-sided quad (corners counter-clockwise seen from the side it faces)."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(corners, [], [(0, 1, 2, 3)])
    if uv:
        layer = mesh.uv_layers.new(name="UVMap")
        for loop, coord in zip(layer.data, ((0, 0), (1, 0), (1, 1), (0, 1))):
            loop.uv = coord
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def unit_square_uvs(mesh):
    """A first UV map, "UVMap": each face's corners on the unit square (quads)."""
    layer = mesh.uv_layers.new(name="UVMap")
    for poly in mesh.polygons:
        for k, loop in enumerate(poly.loop_indices):
            layer.data[loop].uv = ((0, 0), (1, 0), (1, 1), (0, 1))[k % 4]


def lightmap_uv(obj):
    """Gives obj a second UV map "lightmap" by Smart UV Project (5 % island margin), keeping the
    first map active and active for render (what the textures and the exporter's texCoord 0
    read)."""
    mesh = obj.data
    if not mesh.uv_layers:
        unit_square_uvs(mesh)
    layer = mesh.uv_layers.new(name="lightmap")
    mesh.uv_layers.active = layer
    view_layer = bpy.context.view_layer
    for o in view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.uv.smart_project(angle_limit=math.radians(66), margin_method="FRACTION",
                             island_margin=0.05, area_weight=0.0, correct_aspect=True,
                             scale_to_bounds=False)
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.select_set(False)
    mesh.uv_layers.active = mesh.uv_layers[0]
    mesh.uv_layers[0].active_render = True


def check_texcoord1(glb, lightmapped):
    """The written file's primitives carry TEXCOORD_1 exactly on the objects in lightmapped
    (the exporter names each glTF node after its object), and their textures read TEXCOORD_0."""
    with open(glb, "rb") as f:
        data = f.read()
    length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + length])
    have = {}
    for node in doc["nodes"]:
        if "mesh" in node:
            prims = doc["meshes"][node["mesh"]]["primitives"]
            have[node["name"]] = all("TEXCOORD_1" in p["attributes"] for p in prims)
            assert all(("TEXCOORD_1" in p["attributes"]) == have[node["name"]] for p in prims)
    want = {name: name in lightmapped for name in have}
    assert have == want and set(lightmapped) <= set(have), (have, lightmapped)
    for m in doc["materials"]:
        tex = m.get("pbrMetallicRoughness", {}).get("baseColorTexture")
        assert tex is None or tex.get("texCoord", 0) == 0, m
    print(f"roundtrip: TEXCOORD_1 on {sorted(n for n in have if have[n])}, "
          f"not on {sorted(n for n in have if not have[n])}")


def box(name, lo, hi, material):
    """An axis-aligned box without its bottom face (it stands on the floor), faces outward."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    faces = [(4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(v, [], faces)
    unit_square_uvs(mesh)
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def build(outdir, samples, width, height, lightmap=False):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    X, Y, Z = 4.0, 4.0, 2.8  # room [0,X] x [0,Y] x [0,Z], metres
    os.makedirs(outdir, exist_ok=True)
    tex = checker(os.path.join(outdir, "floor_checker.png"), 4, 64, (0.8, 0.8, 0.8), (0.2, 0.2, 0.2))
    floor = lambert("floor", (1.0, 1.0, 1.0), tex)
    wall = lambert("wall", (0.6, 0.6, 0.6))
    red = lambert("red_wall", (0.7, 0.2, 0.2))
    ceiling = lambert("ceiling", (0.7, 0.7, 0.7))
    lit = [quad("floor", [(0, 0, 0), (X, 0, 0), (X, Y, 0), (0, Y, 0)], floor, uv=True),
           quad("ceiling", [(0, 0, Z), (0, Y, Z), (X, Y, Z), (X, 0, Z)], ceiling),
           quad("wall_back", [(0, Y, 0), (X, Y, 0), (X, Y, Z), (0, Y, Z)], wall)]
    quad("wall_left", [(0, 0, 0), (0, Y, 0), (0, Y, Z), (0, 0, Z)], wall)
    lit.append(quad("wall_right", [(X, 0, 0), (X, 0, Z), (X, Y, Z), (X, Y, 0)], red))
    # The window wall (y = 0, facing +y) with a hole x in [1.4, 2.6], z in [1.0, 2.0].
    wx0, wx1, wz0, wz1 = 1.4, 2.6, 1.0, 2.0
    for i, (x0, x1, z0, z1) in enumerate(((0, X, 0, wz0), (0, X, wz1, Z), (0, wx0, wz0, wz1),
                                          (wx1, X, wz0, wz1))):
        quad(f"wall_front_{i}", [(x0, 0, z0), (x0, 0, z1), (x1, 0, z1), (x1, 0, z0)], wall)
    if lightmap:
        lit.append(box("box", (2.5, 1.3, 0.0), (3.3, 2.1, 0.9),
                       lambert("box", (0.3, 0.5, 0.7))))
        # 1 cm in front of the left wall, facing +x, in the camera's view.
        panel = lambert("panel", (0.0, 0.0, 0.0), emission=(1.0, 0.85, 0.6, 2.0))
        lit.append(quad("panel", [(0.01, 0.8, 1.5), (0.01, 1.4, 1.5), (0.01, 1.4, 2.0),
                                  (0.01, 0.8, 2.0)], panel))
        for obj in lit:
            lightmap_uv(obj)

    def light(name, kind, location, energy, rotation=(0, 0, 0), **kw):
        data = bpy.data.lights.new(name, kind)
        data.energy = energy
        if kind != "SUN":
            data.shadow_soft_size = 0.0  # a point source, as in glTF
        else:
            data.angle = 0.0
        for k, v in kw.items():
            setattr(data, k, v)
        obj = bpy.data.objects.new(name, data)
        obj.location = location
        obj.rotation_euler = rotation
        scene.collection.objects.link(obj)
        return obj

    light("lamp", "POINT", (1.2, 2.8, 2.4), 150.0)
    # A spot aimed at the +x wall: Blender lights shine along their local -z.
    light("spot", "SPOT", (2.0, 2.0, 2.2), 300.0, rotation=(0.0, math.radians(-100), 0.0),
          spot_size=math.radians(50), spot_blend=0.2)
    # The sun shines along its local -z; tilted so it enters the window (from -y) downwards.
    light("sun", "SUN", (2.0, -3.0, 4.0), 10.0, rotation=(math.radians(55), 0.0, 0.0))

    cam_data = bpy.data.cameras.new("view")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = math.radians(60)
    cam = bpy.data.objects.new("view", cam_data)
    cam.location = (2.0, 3.8, 1.9)
    cam.rotation_euler = (math.radians(72), 0.0, math.radians(180))  # along -y, 18° down
    scene.collection.objects.link(cam)
    scene.camera = cam

    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    scene.world = world

    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    glb = os.path.join(outdir, "room.glb")
    bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_lights=True,
                              export_cameras=True, export_yup=True)
    if lightmap:
        check_texcoord1(glb, [o.name for o in lit])

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.max_bounces = 16
    scene.cycles.diffuse_bounces = 16
    scene.cycles.sample_clamp_direct = 0.0
    scene.cycles.sample_clamp_indirect = 0.0
    scene.cycles.seed = 1
    scene.render.resolution_x = width
    scene.render.resolution_y = height
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = os.path.join(outdir, "cycles.exr")
    bpy.ops.render.render(write_still=True)
    print(f"roundtrip: wrote {glb} and {scene.render.filepath} ({width}x{height}, {samples} spp)")


def load(path):
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    w, h = img.size
    px = list(img.pixels)  # RGBA rows bottom to top
    lum = [0.2126 * px[4 * i] + 0.7152 * px[4 * i + 1] + 0.0722 * px[4 * i + 2]
           for i in range(w * h)]
    return w, h, lum


def compare(cycles_path, ours_path, mean_tol, region_tol):
    wc, hc, lc = load(cycles_path)
    wo, ho, lo = load(ours_path)
    assert (wc, hc) == (wo, ho), ((wc, hc), (wo, ho))
    mc, mo = sum(lc) / len(lc), sum(lo) / len(lo)
    print(f"roundtrip: mean luminance Cycles {mc:.5g}, vdb_bake {mo:.5g}, ratio {mo / mc:.4f}")
    ok = abs(mo / mc - 1.0) <= mean_tol
    worst = 0.0
    rows = []
    for ry in range(4):
        row = []
        for rx in range(4):
            sc = so = 0.0
            for y in range(ry * hc // 4, (ry + 1) * hc // 4):
                for x in range(rx * wc // 4, (rx + 1) * wc // 4):
                    sc += lc[y * wc + x]
                    so += lo[y * wc + x]
            r = so / sc if sc > 0 else float("inf")
            row.append(r)
            worst = max(worst, abs(r - 1.0))
        rows.append(row)
    for row in reversed(rows):  # top row first
        print("roundtrip: region ratios " + " ".join(f"{r:.3f}" for r in row))
    print(f"roundtrip: worst region |ratio - 1| = {worst:.4f} (limit {region_tol}), "
          f"mean |ratio - 1| = {abs(mo / mc - 1):.4f} (limit {mean_tol})")
    if not ok or worst > region_tol:
        print("roundtrip: FAIL", file=sys.stderr)
        sys.exit(1)


ap = argparse.ArgumentParser()
sub = ap.add_subparsers(dest="cmd", required=True)
b = sub.add_parser("build")
b.add_argument("outdir")
b.add_argument("--samples", type=int, default=256)
b.add_argument("--size", type=int, nargs=2, default=(96, 64))
b.add_argument("--lightmap-uv", action="store_true",
               help="a second UV map on some objects, plus a box and an emissive panel")
c = sub.add_parser("compare")
c.add_argument("cycles")
c.add_argument("ours")
c.add_argument("--mean-tol", type=float, default=0.05)
c.add_argument("--region-tol", type=float, default=0.10)
args = ap.parse_args()
if args.cmd == "build":
    build(args.outdir, args.samples, args.size[0], args.size[1], args.lightmap_uv)
else:
    compare(args.cycles, args.ours, args.mean_tol, args.region_tol)
