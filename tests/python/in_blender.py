"""The vdb_bake module inside Blender's Python (bpy 4.5, CPython 3.11 as Debian 12): a plane
built and triangulated by Blender, handed over as numpy arrays (Mesh.foreach_get, no file),
baked under a point light and queried at Blender's own vertices; the irradiance is the
analytic E = P cos(theta) / (4 pi d^2) of photon_physics_test.cpp's point light over a black
plane (same photons, resolution, radius and 3 % tolerance). Run by run_bpy_module.sh with the
bpy venv's python and PYTHONPATH set to the build's python/ directory."""
import math
import sys

import bpy
import numpy as np

import vdb_bake

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.mesh.primitive_grid_add(x_subdivisions=33, y_subdivisions=33, size=8.0)  # [-4, 4]^2, z = 0
obj = bpy.context.active_object
mesh = obj.data
mesh.calc_loop_triangles()
vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
mesh.vertices.foreach_get("co", vertices)
vertices = vertices.reshape(-1, 3) @ np.asarray(obj.matrix_world, dtype=np.float32)[:3, :3].T
triangles = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
mesh.loop_triangles.foreach_get("vertices", triangles)
triangles = triangles.reshape(-1, 3).astype(np.uint32)

L, r, watts = 4.0, 1.0, 4 * math.pi * 10.0
scene = vdb_bake.Scene.from_arrays(
    np.ascontiguousarray(vertices), triangles, materials=[{"name": "black", "albedo": (0, 0, 0)}],
    point_lights=[{"position": (0, 0, r), "power": (watts,) * 3}], name=obj.name)
print(f"bpy {bpy.app.version_string}, python {sys.version.split()[0]}, {scene}")
cache = vdb_bake.bake(scene, photons=16_000_000, resolution=128, radius=0.15 - 0.5 * 8.0 / 127.0, seed=7)

# Blender's vertices within rho <= 1 of the light's foot (the C++ test's range), the plane
# facing +z (Blender's grid faces +z too, so the front side is lit).
inner = vertices[np.hypot(vertices[:, 0], vertices[:, 1]) <= 1.0 + 1e-6]
normals = np.tile(np.float32([0, 0, 1]), (len(inner), 1))
e = cache.query(np.ascontiguousarray(inner), normals)
size = cache.info["voxel_size"]
origin = np.float64([-L, -L, 0.0])
centres = origin + np.floor((inner - origin) / size + 0.5) * size
d2 = centres[:, 0] ** 2 + centres[:, 1] ** 2 + r * r
expected = watts * (r / np.sqrt(d2)) / (4 * math.pi * d2)
rel = np.abs(e / expected[:, None] - 1.0)
print(f"{len(inner)} Blender vertices, worst relative error {rel.max():.4f} (tolerance 0.03)")
if len(inner) < 20 or rel.max() >= 0.03:
    print("FAIL")
    sys.exit(1)
print("PASS")
