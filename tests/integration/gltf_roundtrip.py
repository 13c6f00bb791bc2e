"""The Blender round trip of issue #19, measured: a scene built in bpy goes out through Blender's
own glTF exporter, vdb_bake renders the .glb from the file's camera and lights, Cycles renders
the same scene, and the two images are compared.

Usage (the bpy venv's python, scripts/install-bpy.sh):
    gltf_roundtrip.py build OUTDIR [--samples N] [--size W H]
        builds the scene, writes OUTDIR/room.glb and OUTDIR/cycles.exr (linear radiance)
    gltf_roundtrip.py compare CYCLES.exr VDB_BAKE.exr [--mean-tol T] [--region-tol R]
        mean luminance within T (relative) and every region mean of a 4 x 4 grid within R

The scene (metres, Blender's Z up): a closed 4 x 4 x 2.8 m room with a window in the -y wall, a
sun shining through the window onto the floor, a point light under the ceiling, a spot aimed at
the +x wall, a checker-textured floor and a camera looking at the window wall. Every material is
a Principled BSDF with no specular (IOR level 0, roughness 1): a Lambertian diffuse surface, the
only material vdb_bake models. The glb carries lights (KHR_lights_punctual), the camera and the
embedded texture; nothing else is passed to vdb_bake.
"""
import argparse
import math
import os
import sys

import bpy


def lambert(name, color, texture=None):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*color, 1.0)
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Specular IOR Level"].default_value = 0.0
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


def build(outdir, samples, width, height):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    X, Y, Z = 4.0, 4.0, 2.8  # room [0,X] x [0,Y] x [0,Z], metres
    os.makedirs(outdir, exist_ok=True)
    tex = checker(os.path.join(outdir, "floor_checker.png"), 4, 64, (0.8, 0.8, 0.8), (0.2, 0.2, 0.2))
    floor = lambert("floor", (1.0, 1.0, 1.0), tex)
    wall = lambert("wall", (0.6, 0.6, 0.6))
    red = lambert("red_wall", (0.7, 0.2, 0.2))
    ceiling = lambert("ceiling", (0.7, 0.7, 0.7))
    quad("floor", [(0, 0, 0), (X, 0, 0), (X, Y, 0), (0, Y, 0)], floor, uv=True)
    quad("ceiling", [(0, 0, Z), (0, Y, Z), (X, Y, Z), (X, 0, Z)], ceiling)
    quad("wall_back", [(0, Y, 0), (X, Y, 0), (X, Y, Z), (0, Y, Z)], wall)
    quad("wall_left", [(0, 0, 0), (0, Y, 0), (0, Y, Z), (0, 0, Z)], wall)
    quad("wall_right", [(X, 0, 0), (X, 0, Z), (X, Y, Z), (X, Y, 0)], red)
    # The window wall (y = 0, facing +y) with a hole x in [1.4, 2.6], z in [1.0, 2.0].
    wx0, wx1, wz0, wz1 = 1.4, 2.6, 1.0, 2.0
    for i, (x0, x1, z0, z1) in enumerate(((0, X, 0, wz0), (0, X, wz1, Z), (0, wx0, wz0, wz1),
                                          (wx1, X, wz0, wz1))):
        quad(f"wall_front_{i}", [(x0, 0, z0), (x0, 0, z1), (x1, 0, z1), (x1, 0, z0)], wall)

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
c = sub.add_parser("compare")
c.add_argument("cycles")
c.add_argument("ours")
c.add_argument("--mean-tol", type=float, default=0.05)
c.add_argument("--region-tol", type=float, default=0.10)
args = ap.parse_args()
if args.cmd == "build":
    build(args.outdir, args.samples, args.size[0], args.size[1])
else:
    compare(args.cycles, args.ours, args.mean_tol, args.region_tol)
