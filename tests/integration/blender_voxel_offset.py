"""Measures where Blender's Cycles draws a VDB voxel: the assumption behind the half-voxel shift
in scripts/blender_render.py (and the recipe in docs/USER_GUIDE.md).

A grid with one active voxel, index (0,0,0), voxel size 1, emitting (no absorption) is rendered
by an orthographic camera looking down -Z; the centroid of the picture is where Cycles puts the
voxel's value. OpenVDB (and vdb_bake's transform) put it at the voxel centre, (0,0); Blender
4.5 draws it at (0.5, 0.5). The test passes while that is so; if a Blender update moves it to
(0,0), drop the shift from scripts/blender_render.py and the guide.

Usage (the bpy venv's python): blender_voxel_offset.py ONE_VOXEL.vdb
(tests/integration/run_blender_voxel_offset.sh writes the file with pyopenvdb first).
"""
import os
import sys
import tempfile

import bpy
import numpy as np

path = sys.argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
assert bpy.ops.object.volume_import(filepath=path, files=[]) == {"FINISHED"}
obj = bpy.context.active_object
assert obj.data.grids.load(), obj.data.grids.error_message
m = obj.data.grids["density"].matrix_object
assert abs(m[0][0] - 1.0) < 1e-6 and abs(m[0][3]) < 1e-6, [list(r) for r in m]

mat = bpy.data.materials.new("emit density")
mat.use_nodes = True
nt = mat.node_tree
nt.nodes.clear()
out = nt.nodes.new("ShaderNodeOutputMaterial")
pv = nt.nodes.new("ShaderNodeVolumePrincipled")
attr = nt.nodes.new("ShaderNodeAttribute")
attr.attribute_name = "density"
pv.inputs["Density"].default_value = 0.0
pv.inputs["Emission Color"].default_value = (0.05, 0.05, 0.05, 1.0)
nt.links.new(attr.outputs["Fac"], pv.inputs["Emission Strength"])
nt.links.new(pv.outputs["Volume"], out.inputs["Volume"])
obj.data.materials.append(mat)

cam_data = bpy.data.cameras.new("ortho")
cam_data.type = "ORTHO"
cam_data.ortho_scale = 4.0  # the picture spans [-2, 2] in x and y
cam = bpy.data.objects.new("ortho", cam_data)
scene.collection.objects.link(cam)
cam.location = (0.0, 0.0, 10.0)
scene.camera = cam
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.cycles.use_denoising = False
scene.cycles.volume_step_rate = 0.25
size = 64
scene.render.resolution_x = scene.render.resolution_y = size
scene.render.image_settings.file_format = "OPEN_EXR"
with tempfile.TemporaryDirectory() as tmp:
    scene.render.filepath = os.path.join(tmp, "voxel.exr")
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(scene.render.filepath)
    px = np.array(img.pixels[:], dtype=np.float64).reshape(size, size, 4)[:, :, 0]
assert px.max() > 0, "the voxel is not visible"
px = np.where(px > 0.05 * px.max(), px, 0.0)
rows, cols = np.mgrid[0:size, 0:size]  # Blender stores rows bottom-up: row 0 is y = -2
x = ((cols + 0.5) / size * 4.0 - 2.0)
y = ((rows + 0.5) / size * 4.0 - 2.0)
cx, cy = (x * px).sum() / px.sum(), (y * px).sum() / px.sum()
print(f"blender {bpy.app.version_string}: voxel (0,0,0) drawn centred at ({cx:.3f}, {cy:.3f})")
assert abs(cx - 0.5) < 0.1 and abs(cy - 0.5) < 0.1, (
    f"Cycles now draws voxel (0,0,0) at ({cx:.3f}, {cy:.3f}), not (0.5, 0.5): remove the "
    "half-voxel shift from scripts/blender_render.py and docs/USER_GUIDE.md")
