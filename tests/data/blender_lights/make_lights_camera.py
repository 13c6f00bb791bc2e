"""Writes lights_camera.glb with Blender's own glTF exporter (bpy 4.5, default 'Standard' lighting
mode): a plane, a point light, a spot, a sun and a camera. tests/scene/light_import_test.cpp
(BlenderExportedGlb) checks vdb_bake's import of it against the values set here.
Run: ~/.cache/vdb_bake/bpy-venv/bin/python make_lights_camera.py -- lights_camera.glb"""
import math
import sys

import bpy

bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y = 400, 300
bpy.ops.mesh.primitive_plane_add(size=4, location=(0, 0, 0))
pt = bpy.data.lights.new("Bulb", "POINT")
pt.energy = 100.0
pt.color = (1.0, 0.5, 0.25)
o = bpy.data.objects.new("BulbObj", pt)
o.location = (1, 2, 3)
sc.collection.objects.link(o)
sp = bpy.data.lights.new("Spot", "SPOT")
sp.energy = 200.0
sp.spot_size = math.radians(60)
sp.spot_blend = 0.25
o = bpy.data.objects.new("SpotObj", sp)
o.location = (0, 0, 2)
o.rotation_euler = (math.radians(30), 0, 0)
sc.collection.objects.link(o)
su = bpy.data.lights.new("Sun", "SUN")
su.energy = 3.0
o = bpy.data.objects.new("SunObj", su)
o.rotation_euler = (0, math.radians(45), 0)
sc.collection.objects.link(o)
cam = bpy.data.cameras.new("CamData")
cam.lens = 35
o = bpy.data.objects.new("CamObj", cam)
o.location = (0, -6, 2)
o.rotation_euler = (math.radians(80), 0, 0)
sc.collection.objects.link(o)
bpy.ops.export_scene.gltf(filepath=sys.argv[-1], export_format='GLB', export_lights=True,
                          export_cameras=True)
# Blender's vertical angle for the 400x300 frame (sensor fit AUTO: the angle is the width's).
print("yfov", 2 * math.atan(math.tan(cam.angle / 2) * 300 / 400))
