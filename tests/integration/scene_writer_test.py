"""The add-on's scene writer (tools/blender/vdb_bake_addon/scene_writer.py) in bpy (Blender 4.5):
what it writes for each light type, the camera's sensor fits, a mirrored object's winding and a
textured material, and the one warning per thing it cannot translate, by message. The file it
writes is then loaded by vdb_bake itself (`vdb_bake voxelize`), so every key is one the scene
format takes.

Usage (the bpy venv's python): scene_writer_test.py WORK_DIR VDB_BAKE_EXECUTABLE
"""
import importlib.util
import json
import math
import os
import subprocess
import sys

import bpy
from mathutils import Vector

work, vdb_bake = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
spec = importlib.util.spec_from_file_location(
    "scene_writer", os.path.join(repo, "tools", "blender", "vdb_bake_addon", "scene_writer.py"))
scene_writer = importlib.util.module_from_spec(spec)
spec.loader.exec_module(scene_writer)
os.makedirs(work, exist_ok=True)
failures = []


def check(cond, msg):
    if not cond:
        failures.append(str(msg))


def close(a, b, tol=1e-5):
    return all(abs(x - y) <= tol for x, y in zip(a, b)) and len(a) == len(b)


bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.resolution_x, sc.render.resolution_y = 200, 100


def principled(name, **inputs):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    for k, v in inputs.items():
        p.inputs[k].default_value = v
    return m


def quad(name, mat, z=0.0, scale=(1, 1, 1)):
    me = bpy.data.meshes.new(name)
    me.from_pydata([(0, 0, z), (1, 0, z), (1, 1, z), (0, 1, z)], [], [(0, 1, 2, 3)])
    me.materials.append(mat)
    me.uv_layers.new(name="UVMap")
    ob = bpy.data.objects.new(name, me)
    ob.scale = scale
    sc.collection.objects.link(ob)
    return ob


def light(name, kind, location=(0, 0, 3), **props):
    ld = bpy.data.lights.new(name, kind)
    for k, v in props.items():
        setattr(ld, k, v)
    ob = bpy.data.objects.new(name, ld)
    ob.location = location
    sc.collection.objects.link(ob)
    return ob


# Translates whole: a floor, a mirrored copy (negative scale: its winding must be kept), a
# textured material, each light type, a constant world, a camera of vertical sensor fit.
floor = principled("floor", **{"Base Color": (0.5, 0.4, 0.3, 1), "Roughness": 0.3, "Metallic": 0.2,
                               "IOR": 1.45, "Specular IOR Level": 0.4, "Transmission Weight": 0.1,
                               "Emission Color": (1, 0.5, 0.25, 1), "Emission Strength": 2.0})
quad("Floor", floor)
quad("Mirrored", floor, z=1.0, scale=(-1, 1, 1))
img = bpy.data.images.new("checker", 4, 4)  # generated: no file, written into the folder
tex = principled("textured")
node = tex.node_tree.nodes.new("ShaderNodeTexImage")
node.image = img
tex.node_tree.links.new(node.outputs["Color"], tex.node_tree.nodes["Principled BSDF"].inputs["Base Color"])
quad("Textured", tex, z=2.0)
# A roughness map (Non-Color, 2 x 2: 0.2, 0.4, 0.6, 0.8) and a constant metallic 0.3: packed as a
# metallic-roughness map, G the roughness, B 1 (the metallic factor keeps 0.3).
rmap = bpy.data.images.new("rough", 2, 2)
rmap.colorspace_settings.name = "Non-Color"
rmap.pixels.foreach_set([v for r in (0.2, 0.4, 0.6, 0.8) for v in (r, r, r, 1.0)])
rough = principled("roughmapped", **{"Metallic": 0.3})
rnode = rough.node_tree.nodes.new("ShaderNodeTexImage")
rnode.image = rmap
rough.node_tree.links.new(rnode.outputs["Color"], rough.node_tree.nodes["Principled BSDF"].inputs["Roughness"])
quad("RoughMapped", rough, z=7.0)
# Hidden in the viewport (the eye) but rendered: written. In a collection disabled in renders:
# left out, silently (as Cycles leaves it out).
quad("Hidden", principled("hidden"), z=5.0).hide_set(True)
off = bpy.data.collections.new("Off")
sc.collection.children.link(off)
off.hide_render = True
off_ob = quad("Offstage", principled("offstage"), z=6.0)
sc.collection.objects.unlink(off_ob)
off.objects.link(off_ob)
light("Bulb", "POINT", energy=50.0, color=(1, 0.5, 0.5), shadow_soft_size=0.2)
spot = light("Spot", "SPOT", energy=80.0, spot_size=math.radians(60), spot_blend=0.25, shadow_soft_size=0.0)
spot.rotation_euler = (0.0, 0.0, 0.0)  # points down (-Z)
sun = light("Sun", "SUN", energy=3.0, angle=math.radians(5))
# A light's node tree as Blender makes it (Emission, white, strength 1) changes nothing: Blender 5
# gives every light one (use_nodes is always on there), 4.5 when Use Nodes is turned on.
if not scene_writer.uses_nodes(spot.data):
    spot.data.use_nodes = True
check(scene_writer.uses_nodes(spot.data) and scene_writer.uses_nodes(sun.data) == (bpy.app.version >= (5, 0, 0)),
      "lights' node trees")
area = light("Panel", "AREA", shape="ELLIPSE", size=0.5, size_y=0.25, energy=40.0)
area.scale = (2.0, 2.0, 1.0)
world = bpy.data.worlds.new("W")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.2, 0.3, 0.4, 1)
world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.5
sc.world = world
cd = bpy.data.cameras.new("Cam")
cd.sensor_fit = "VERTICAL"
cd.sensor_height = 24.0
cd.lens = 30.0
cam = bpy.data.objects.new("Cam", cd)
cam.location = (0.5, -3.0, 1.0)
cam.rotation_euler = (math.radians(90), 0, 0)  # looks along +Y
sc.collection.objects.link(cam)
sc.camera = cam

path = os.path.join(work, "whole_scene.json")
warnings = scene_writer.write_scene(bpy.context, path)
check(warnings == [], f"warnings for a scene that translates whole: {warnings}")
with open(path) as f:
    j = json.load(f)
# Blender (x, y, z) -> scene (x, z, -y).
check(close(j["point_lights"][0]["position"], [0, 3, 0]), j["point_lights"])
check(close(j["point_lights"][0]["power"], [50, 25, 25]), j["point_lights"])
check(j["point_lights"][0]["radius"] == float(bpy.data.lights["Bulb"].shadow_soft_size) and
      j["point_lights"][0]["soft_falloff"] is True, j["point_lights"])
s = j["spot_lights"][0]
check(close(s["direction"], [0, -1, 0]) and abs(s["outer_angle_deg"] - 30) < 1e-4 and
      abs(s["blend"] - 0.25) < 1e-6 and close(s["intensity"], [80 / (4 * math.pi)] * 3) and
      "radius" not in s, s)
d = j["directional_lights"][0]
check(close(d["direction"], [0, -1, 0]) and abs(d["angle_deg"] - 5) < 1e-4 and close(d["irradiance"], [3] * 3), d)
a = j["area_lights"][0]
check(a["shape"] == "ellipse" and abs(a["size"] - 1.0) < 1e-6 and abs(a["size_y"] - 0.5) < 1e-6 and
      close(a["direction"], [0, -1, 0]) and close(a["x_axis"], [1, 0, 0]) and close(a["power"], [40] * 3), a)
check(close(j["environment"]["radiance"], [0.1, 0.15, 0.2]), j["environment"])
c = j["cameras"][0]
# Vertical fit: 24 mm over 30 mm spans the image height, the shorter side: fov = 2 atan(12 / 30).
check(abs(c["fov"] - math.degrees(2 * math.atan(12 / 30))) < 1e-4, c)
check(close(c["eye"], [0.5, 1.0, 3.0]) and close([t - e for t, e in zip(c["target"], c["eye"])], [0, 0, -1]) and
      close(c["up"], [0, 1, 0]), c)
meshes = {m["file"]: m["material"] for m in j["meshes"]}
fl = meshes[os.path.join("whole_scene", "floor.obj")]
check(close(fl["albedo"], [0.5, 0.4, 0.3]) and abs(fl["roughness"] - 0.3) < 1e-6 and
      abs(fl["metallic"] - 0.2) < 1e-6 and abs(fl["ior"] - 1.45) < 1e-6 and
      abs(fl["specular"] - 0.4) < 1e-6 and abs(fl["transmission"] - 0.1) < 1e-6 and
      close(fl["emission"], [2, 1, 0.5]), fl)
rm = meshes[os.path.join("whole_scene", "roughmapped.obj")]
check(rm["roughness"] == 1.0 and abs(rm["metallic"] - 0.3) < 1e-6 and
      rm.get("metallic_roughness_texture") == os.path.join("whole_scene", "roughmapped_metallic_roughness.png"), rm)
packed = bpy.data.images.load(os.path.join(work, "whole_scene", "roughmapped_metallic_roughness.png"))
packed.colorspace_settings.name = "Non-Color"
pp = list(packed.pixels)
check(all(abs(pp[4 * k + 1] - r) < 1.5 / 255 and abs(pp[4 * k + 2] - 1.0) < 1e-6
          for k, r in enumerate((0.2, 0.4, 0.6, 0.8))), f"packed map {pp}")
check(os.path.join("whole_scene", "hidden.obj") in meshes, f"a viewport-hidden object was left out: {sorted(meshes)}")
check(os.path.join("whole_scene", "offstage.obj") not in meshes, f"an object of a collection disabled in renders was written")
tx = meshes[os.path.join("whole_scene", "textured.obj")]
check(tx["albedo"] == [1.0, 1.0, 1.0] and tx["albedo_texture"] == os.path.join("whole_scene", "checker.png") and
      os.path.isfile(os.path.join(work, "whole_scene", "checker.png")), tx)


def triangles(obj_path):
    v, tris = [], []
    with open(obj_path) as f:
        for line in f:
            p = line.split()
            if p and p[0] == "v":
                v.append(Vector([float(x) for x in p[1:4]]))
            elif p and p[0] == "f":
                tris.append([v[int(q.split("/")[0]) - 1] for q in p[1:4]])
    return tris


# Every triangle's normal (counter-clockwise) as Blender's: +Z for both quads, scene +Y; the
# mirrored one's faces flipped by its matrix are wound back.
tris = triangles(os.path.join(work, "whole_scene", "floor.obj"))
check(len(tris) == 4, len(tris))
for t in tris:
    n = (t[1] - t[0]).cross(t[2] - t[0]).normalized()
    check((n - Vector((0, 1, 0))).length < 1e-5, f"a triangle's normal {tuple(n)}, want (0, 1, 0)")
tt = triangles(os.path.join(work, "whole_scene", "textured.obj"))
check(len(tt) == 2, len(tt))
with open(os.path.join(work, "whole_scene", "textured.obj")) as f:
    check(sum(line.startswith("vt ") for line in f) == 6, "textured.obj has no UVs per corner")
# vdb_bake reads it.
r = subprocess.run([vdb_bake, "voxelize", path, "-o", os.path.join(work, "whole.vdb"), "--resolution", "8",
                    "--quiet"], capture_output=True, text=True)
check(r.returncode == 0, f"vdb_bake voxelize refused the scene file: {r.stderr.strip()}")

# --- what does not translate: one warning each, naming it ----------------------------------------
glass = bpy.data.materials.new("glassy")
glass.use_nodes = True
nt = glass.node_tree
nt.nodes.remove(nt.nodes["Principled BSDF"])
g = nt.nodes.new("ShaderNodeBsdfGlass")
nt.links.new(g.outputs["BSDF"], nt.nodes["Material Output"].inputs["Surface"])
glass.diffuse_color = (0.2, 0.4, 0.6, 1)
quad("Glassy", glass, z=3.0)
coat = principled("coated", **{"Coat Weight": 0.5})
noise = coat.node_tree.nodes.new("ShaderNodeTexNoise")
coat.node_tree.links.new(noise.outputs["Fac"], coat.node_tree.nodes["Principled BSDF"].inputs["Roughness"])
quad("Coated", coat, z=4.0)
area.data.spread = math.radians(90)
spot.data.node_tree.nodes["Emission"].inputs["Strength"].default_value = 2.0  # scales the light
bpy.data.objects["Bulb"].visible_camera = True
sky = world.node_tree.nodes.new("ShaderNodeTexSky")
world.node_tree.links.new(sky.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
vol = bpy.data.volumes.new("Smoke")
vol_ob = bpy.data.objects.new("Smoke", vol)
sc.collection.objects.link(vol_ob)
inst = bpy.data.objects.new("Instance", None)
inst.instance_type = "COLLECTION"
inst.instance_collection = off
sc.collection.objects.link(inst)
sc.unit_settings.scale_length = 0.01
cd.shift_x = 0.1
warnings = scene_writer.write_scene(bpy.context, os.path.join(work, "partial_scene.json"))
want = [
    "scene 'Scene': Unit Scale 0.01 is ignored, as Cycles ignores it: one Blender unit is one metre",
    "object 'Smoke': a volume object does not translate (only surfaces are baked); left out",
    "object 'Instance': a collection instance does not translate (its collection's own objects do); left out",
    "material 'coated': its Roughness comes from a 'ShaderNodeTexNoise' node; only an Image Texture node (or a value) translates, its value is used",
    "material 'coated': Coat Weight 0.5 does not translate (vdb_bake's surface is diffuse + GGX specular + glass)",
    "material 'glassy': not a Principled BSDF into the material output; its viewport colour is used as a Lambert albedo",
    "light 'Bulb': it is visible to the camera in Blender; vdb_bake's camera does not see lights",
    "light 'Spot': its node tree does not translate; its colour and power are used",
    "light 'Panel': spread 90.0 degrees does not translate; 180 (Lambertian) is used",
    "world 'W': its Background colour or strength is linked (a sky texture or an image); only a constant colour translates, no sky is used",
    "camera 'Cam': its lens shift does not translate; it is left out",
]
for w in want:
    check(w in warnings, f"missing warning: {w}\n  got: {warnings}")
check(len(warnings) == len(want), f"{len(warnings)} warnings, want {len(want)}: {warnings}")
with open(os.path.join(work, "partial_scene.json")) as f:
    pj = json.load(f)
check("environment" not in pj, "a linked sky was written as a colour")
check(close(next(m["material"]["albedo"] for m in pj["meshes"] if m["file"].endswith("glassy.obj")), [0.2, 0.4, 0.6]),
      "the glass material's viewport colour")
cd.type = "ORTHO"
warnings = scene_writer.write_scene(bpy.context, os.path.join(work, "ortho_scene.json"))
check("camera 'Cam': an orthographic camera does not translate (vdb_bake's are perspective); the scene file has no camera"
      in warnings, warnings)

if failures:
    print("FAIL:\n  " + "\n  ".join(failures), file=sys.stderr)
    sys.exit(1)
print("scene writer: every light type, the camera, winding and textures as Blender's; "
      f"{len(want)} warnings by message; vdb_bake reads the file")
