"""A Blender spot of blend 0.3 on a plane, Cycles against vdb_bake from Blender's glTF export
(issue #30: the exporter keeps only the cone's two angles; vdb_bake gets Blender's smoothstep edge
back from a file whose generator is Blender's exporter).

Usage (the bpy venv's python; run_cycles_spot_edge.sh):
    cycles_spot_edge.py WORK_DIR VDB_BAKE_EXECUTABLE

A 6 x 6 m Lambert plane (albedo 0.5, Specular IOR Level 0, roughness 1), a 200 W spot 2 m above
its centre pointing straight down (size 60 degrees, blend 0.3, radius 0), a black world, a camera
3 m above looking down (orthographic in Cycles would differ from vdb_bake's pinhole: both are
perspective, the same field of view). Cycles renders direct light only (a lone plane: every bounce
leaves), 64 x 64, 1024 spp; vdb_bake renders the .glb in path mode, 256 spp. Compared in rings
about the centre (the light is round): every ring's mean within 2 % of the centre's value, which
is far above both renderers' noise in a ring (~0.3 %) and far below the 10 % the glTF t^2 edge
was off by in the band (issue #30). The band itself (blend 0.3 of the cone: 25 to 30 degrees off
the axis, 0.93 to 1.15 m out) spans rings 21 to 26 of the 32.
"""
import math
import os
import subprocess
import sys

import bpy
import numpy as np

work, vdb_bake = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
os.makedirs(work, exist_ok=True)
N, FOV = 64, math.radians(50.0)

bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
m = bpy.data.materials.new("floor")
m.use_nodes = True
p = m.node_tree.nodes["Principled BSDF"]
p.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1)
p.inputs["Roughness"].default_value = 1.0
p.inputs["Specular IOR Level"].default_value = 0.0
bpy.ops.mesh.primitive_plane_add(size=6.0)
bpy.context.active_object.data.materials.append(m)
sd = bpy.data.lights.new("Spot", "SPOT")
sd.energy = 200.0
sd.spot_size = math.radians(60.0)
sd.spot_blend = 0.3
sd.shadow_soft_size = 0.0
so = bpy.data.objects.new("Spot", sd)
so.location = (0, 0, 2.0)
sc.collection.objects.link(so)
cd = bpy.data.cameras.new("Down")
cd.sensor_fit = "HORIZONTAL"
cd.angle = FOV
co = bpy.data.objects.new("Down", cd)
co.location = (0, 0, 3.0)
sc.collection.objects.link(co)
sc.camera = co
w = bpy.data.worlds.new("black")
w.use_nodes = True
w.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
sc.world = w
sc.render.resolution_x = sc.render.resolution_y = N  # before the export: it writes the aspect
glb = os.path.join(work, "spot.glb")
bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_lights=True, export_cameras=True)

sc.render.engine = "CYCLES"
c = sc.cycles
c.device, c.samples, c.use_adaptive_sampling, c.use_denoising = "CPU", 1024, False, False
c.max_bounces = 0
c.pixel_filter_type, c.filter_width = "BOX", 1.0
sc.view_settings.view_transform = "Standard"
sc.render.image_settings.file_format = "OPEN_EXR"
sc.render.image_settings.color_depth = "32"
cyc = os.path.join(work, "cycles.exr")
sc.render.filepath = cyc
bpy.ops.render.render(write_still=True)
ours = os.path.join(work, "vdb_bake.exr")
subprocess.run([vdb_bake, "render", glb, "--mode", "path", "--spp", "256", "--camera", "Down",
                "--width", str(N), "--height", str(N), "-o", ours, "--quiet"], check=True)


def load(path):
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    px = np.empty(N * N * 4, dtype=np.float32)
    img.pixels.foreach_get(px)
    return px.reshape(N, N, 4)[::-1, :, 0].astype(np.float64)


a, b = load(ours), load(cyc)
y, x = np.mgrid[0:N, 0:N]
ring = np.hypot(x + 0.5 - N / 2, y + 0.5 - N / 2).astype(int)
peak = b[ring <= 2].mean()
bad = []
for r in range(0, N // 2):
    sel = ring == r
    ra, rb = a[sel].mean(), b[sel].mean()
    print(f"cycles_spot_edge: ring {r:2d}: vdb_bake {ra:.5f}  Cycles {rb:.5f}  ({100 * (ra - rb) / peak:+.2f} % of the peak)")
    if not abs(ra - rb) <= 0.02 * peak:
        bad.append(r)
if not np.isfinite(a).all():
    bad.append("non-finite")
if bad:
    print(f"cycles_spot_edge: FAIL: rings {bad} differ by more than 2 % of the peak", file=sys.stderr)
    sys.exit(1)
print("cycles_spot_edge: PASS")
