"""Imports a vdb_bake bake into Blender (PyPI `bpy`, Blender as a python module) and checks what
Blender sees: the grids by name and type, loaded, in world space (the volume's bounds are the
scene's bounding box) and with the cache's voxel size.

Usage (the bpy venv's python, scripts/install-bpy.sh):
    blender_import.py FILE.vdb SCENE.obj COLOR_GRID
"""
import sys

import bpy

path, obj_path, color_name = sys.argv[1:4]

lo = [float("inf")] * 3
hi = [-float("inf")] * 3
for line in open(obj_path):
    f = line.split()
    if f and f[0] == "v":
        for a in range(3):
            lo[a] = min(lo[a], float(f[a + 1]))
            hi[a] = max(hi[a], float(f[a + 1]))

bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.object.volume_import(filepath=path, files=[])
assert result == {"FINISHED"}, result
obj = bpy.context.active_object
assert obj is not None and obj.type == "VOLUME", obj
volume = obj.data
assert volume.grids.load(), volume.grids.error_message
grids = {g.name: g for g in volume.grids}
print("blender", bpy.app.version_string, "sees", sorted(grids))

for name, data_type, channels in (("density", "FLOAT", 1), (color_name, "VECTOR_FLOAT", 3),
                                  ("emission", "VECTOR_FLOAT", 3), ("irradiance", "VECTOR_FLOAT", 3),
                                  ("cluster_count", "FLOAT", 1)):
    assert name in grids, (name, sorted(grids))
    g = grids[name]
    assert g.data_type == data_type, (name, g.data_type)
    assert g.channels == channels, (name, g.channels)
    assert g.load(), (name, volume.grids.error_message)
# Blender lists grids by name; its renderers read the grid the material's Principled Volume
# names as Density Attribute, "density" by default.
principled = bpy.data.materials.new("probe")
principled.use_nodes = True
node = principled.node_tree.nodes.new("ShaderNodeVolumePrincipled")
assert node.inputs["Density Attribute"].default_value == "density"

# One shared transform: index -> world is a uniform scale by the voxel size, origin at the
# scene's bbox minimum (voxel (0,0,0) is centred there).
m = grids["density"].matrix_object
voxel = m[0][0]
assert voxel > 0
for name in ("density", color_name, "irradiance"):
    mm = grids[name].matrix_object
    for r in range(4):
        for c in range(4):
            assert abs(mm[r][c] - m[r][c]) <= 1e-6 * voxel, (name, r, c, mm[r][c], m[r][c])
for a in range(3):
    assert abs(m[a][a] - voxel) <= 1e-6 * voxel, m
    assert abs(m[a][3] - lo[a]) <= 1e-4 * voxel, (a, m[a][3], lo[a])

# The volume's bounds (what the viewport draws) hold the scene's bounding box; Blender rounds
# them out to whole 8^3 leaf nodes, so they may exceed it by up to 8 voxels.
bpy.context.view_layer.update()
corners = [tuple(c) for c in obj.bound_box]
blo = [min(c[a] for c in corners) for a in range(3)]
bhi = [max(c[a] for c in corners) for a in range(3)]
for a in range(3):
    assert lo[a] - 8.5 * voxel <= blo[a] <= lo[a] + 0.01 * voxel, ("min", a, blo[a], lo[a], voxel)
    assert hi[a] - 0.01 * voxel <= bhi[a] <= hi[a] + 8.5 * voxel, ("max", a, bhi[a], hi[a], voxel)
print(f"blender: density + {color_name} loaded; bounds {blo} .. {bhi} hold the scene's "
      f"{lo} .. {hi} (voxel {voxel:.4g})")
