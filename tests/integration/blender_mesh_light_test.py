"""The add-on's "Bake light onto meshes" (issue #32 part 1) end to end in bpy (Blender 4.5 as a
python module): the Cornell box built in Blender from data/cornell/cornell_box.obj, baked by the
add-on (the CLI), its light written onto the meshes as a colour attribute through the Python
module's Cache.light_mesh, and a Cycles frame of the light materials alone compared with
`vdb_bake render --mode direct` of the same bake from the same camera.

Usage (the bpy venv's python; tests/integration/run_blender_mesh_light.sh):
    blender_mesh_light_test.py WORK_DIR VDB_BAKE_EXECUTABLE PYTHON_MODULE_DIR [--picture PNG]

--picture also renders docs/images/cornell_blender_colors.png (320 x 320, 32 samples, sRGB PNG,
Standard view) from a bake of --resolution 128 and 4e6 photons instead of the test's.

The scene: the Cornell box's 16 faces as 8 Blender objects (quads, so the add-on triangulates
them) and a small mirrored, subdivided cube on the floor with an object-linked material (not in
the --picture frame), in metres and Z up (the OBJ's millimetres, Y up, turned as Blender's OBJ importer turns
them); Lambert Principled materials of the OBJ's Kd (the floor's Base Color an 8 x 8 checker
texture of Kd and 0.6 Kd through its UV map, so a texture and a UV map travel through the
refinement); the light a Principled emission of Ke; the camera of data/cornell/cornell.json.

The comparison. Cycles renders only the variant materials: no lights (the box has none), a
black world, no bounces (max bounces 0), 16 samples, Standard view, exposure 0, 32-bit linear
EXR. What it shows at a pixel is Emission(light attribute x base colour) + own emission: the
mesh's corners' E/pi interpolated, times the albedo. `vdb_bake render --mode direct --filter
trilinear` shows albedo/pi x the cached irradiance at each primary hit (plus emission) through
the same lookup Cache.light_mesh makes (trilinear, its default for an octree), 16 spp, from the
scene file's camera (the add-on's scene writer writes Blender's camera as its first camera), at
the same 96 x 96 pixels. Tolerance, fixed before the test was first run: each region of a 4 x 4
grid, luminance mean a (Cycles) and b (direct), |a - b| <= 5 % of max(b, F), F = 0.25 x the
direct frame's mean luminance: a region darker than a quarter of the frame's mean is held to
an absolute 5 % of that floor instead (a nearly black region's relative difference is noise of
a few photons' worth, not the transfer). The mesh's refinement tolerance is the module's
default, 5 %, of the interpolated light at midpoints and centres: region means average that
well below 5 %.

Around it: the attribute's name, type and domain on every object, the original meshes kept
(fake user, named on the object), the refined triangle counts, refine=False keeping the
triangulated topology, the panel's triangle cap and the operator's tolerance reaching the module,
later runs (from the originals again), Restore, Bake GI refused while the scene carries the
light, the mirrored subdivided cube's new mesh (where, which winding, its modifier off and back,
its object-linked slot), and the operator's refusals by
message, each leaving every mesh and material as it was: the module not importable (no
module folder, a folder without it), a missing file, a bake of another scene.
"""
import importlib.machinery
import math
import os
import subprocess
import sys
import time

import bpy
import numpy as np

args = [a for a in sys.argv[1:]]
picture = None
if "--picture" in args:
    i = args.index("--picture")
    picture = os.path.abspath(args[i + 1])
    del args[i:i + 2]
work, vdb_bake, module_dir = (os.path.abspath(a) for a in args[:3])
here = os.path.dirname(os.path.abspath(__file__))
repo = os.path.dirname(os.path.dirname(here))
os.makedirs(work, exist_ok=True)
t_start = time.time()
W = H = 96
RESOLUTION, PHOTONS = 64, 400000  # the bake: a few seconds
if picture:  # the docs' picture: a smoother bake (the comparison runs on it too)
    RESOLUTION, PHOTONS = 128, 4000000


def check(cond, msg):
    if not cond:
        print(f"FAIL: {msg}", file=sys.stderr)
        sys.exit(1)


# --- the add-on, installed from its zip ---------------------------------------------------------
zip_path = os.path.join(work, "vdb_bake_addon.zip")
subprocess.run([sys.executable, os.path.join(repo, "tools/blender/make_addon_zip.py"), zip_path],
               check=True)
bpy.ops.wm.read_factory_settings(use_empty=True)
check(bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True) == {"FINISHED"}, "addon_install")
check(bpy.ops.preferences.addon_enable(module="vdb_bake_addon") == {"FINISHED"}, "addon_enable")
check(hasattr(bpy.ops.vdb_bake, "light_meshes") and hasattr(bpy.ops.vdb_bake, "restore_meshes"),
      "the light operators are not registered")
from vdb_bake_addon import mesh_light  # noqa: E402  (installed just above)

scene = bpy.context.scene


# --- the Cornell box, from its OBJ --------------------------------------------------------------
def read_obj(path):
    """{object: (material, [quad of (x, y, z) mm])} and {material: (Kd, Ke)}."""
    verts, objects, name, mtl = [], {}, None, None
    for line in open(path):
        f = line.split()
        if not f or f[0].startswith("#"):
            continue
        if f[0] == "v":
            verts.append(tuple(float(x) for x in f[1:4]))
        elif f[0] == "o":
            name = f[1]
        elif f[0] == "usemtl":
            mtl = f[1]
        elif f[0] == "f":
            objects.setdefault(name, (mtl, []))[1].append([verts[int(i.split("/")[0]) - 1] for i in f[1:]])
    mats, cur = {}, None
    for line in open(os.path.join(os.path.dirname(path), "cornell_box.mtl")):
        f = line.split()
        if f and f[0] == "newmtl":
            cur = f[1]
            mats[cur] = [None, (0.0, 0.0, 0.0)]
        elif f and f[0] in ("Kd", "Ke"):
            mats[cur][0 if f[0] == "Kd" else 1] = tuple(float(x) for x in f[1:4])
    return objects, mats


def to_blender(p):
    """The OBJ's Y-up millimetres as Blender's Z-up metres: (x, y, z) -> (x, -z, y) / 1000."""
    return (p[0] / 1000.0, -p[2] / 1000.0, p[1] / 1000.0)


def checker_image(kd):
    n, size = 8, 64
    px = np.empty((size, size, 4), np.float32)
    yy, xx = np.mgrid[0:size, 0:size]
    dark = ((xx // (size // n)) + (yy // (size // n))) % 2 == 1
    px[..., :3] = np.where(dark[..., None], 0.6 * np.array(kd), np.array(kd))
    px[..., 3] = 1.0
    img = bpy.data.images.new("floor_checker", size, size, alpha=False, float_buffer=True)
    img.colorspace_settings.name = "Linear Rec.709"
    img.pixels.foreach_set(px.ravel())
    path = os.path.join(work, "floor_checker.exr")
    img.filepath_raw = path
    img.file_format = "OPEN_EXR"
    img.save()
    bpy.data.images.remove(img)
    img = bpy.data.images.load(path)
    img.colorspace_settings.name = "Linear Rec.709"
    return img


objs, mtl = read_obj(os.path.join(repo, "data/cornell/cornell_box.obj"))
materials = {}
for mname, (kd, ke) in mtl.items():
    m = bpy.data.materials.new(mname)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*kd, 1.0)
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Specular IOR Level"].default_value = 0.0
    if max(ke) > 0:
        p.inputs["Emission Color"].default_value = (*(c / max(ke) for c in ke), 1.0)
        p.inputs["Emission Strength"].default_value = max(ke)
    materials[mname] = m
floor_mat = materials["white"].copy()
floor_mat.name = "white_floor"
fp = floor_mat.node_tree.nodes["Principled BSDF"]
tex = floor_mat.node_tree.nodes.new("ShaderNodeTexImage")
tex.image = checker_image(mtl["white"][0])
tex.interpolation = "Closest"
floor_mat.node_tree.links.new(tex.outputs["Color"], fp.inputs["Base Color"])

box = []
for oname, (mname, quads) in objs.items():
    verts, faces = [], []
    for q in quads:
        faces.append(tuple(range(len(verts), len(verts) + len(q))))
        verts.extend(to_blender(v) for v in q)
    me = bpy.data.meshes.new(oname)
    me.from_pydata(verts, [], faces)
    me.materials.append(floor_mat if oname == "floor" else materials[mname])
    if oname == "floor":  # UVs over the floor's extent (x, y in Blender)
        uv = me.uv_layers.new(name="UVMap")
        for loop in me.loops:
            co = me.vertices[loop.vertex_index].co
            uv.data[loop.index].uv = (co.x / 0.5528, (co.y + 0.5592) / 0.5592)
    ob = bpy.data.objects.new(oname, me)
    scene.collection.objects.link(ob)
    box.append(ob)
check(len(box) == 8, f"{len(box)} objects from the OBJ")
input_triangles = {ob.name: sum(len(p.vertices) - 2 for p in ob.data.polygons) for ob in box}

def world_triangles(ob, me):
    """(T, 3, 3) world-space triangles of @me under @ob's transform, from its loop triangles."""
    me.calc_loop_triangles()
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    tri = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", tri)
    m = np.array(ob.matrix_world)
    w = co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    return w[tri.reshape(-1, 3)]


def signed_volume(t):
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


# On the floor near the front, by the red wall, in the frame (inside the box's bounds, so the
# voxel size is the box's): a 6 cm mirrored cube (scale -x) with a Subdivision modifier and an
# object-linked material slot (red over the mesh's white).
cube = None
if not picture:  # the docs' picture is the Cornell box alone
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=(0.45, -0.1, 0.031))
    cube = bpy.context.active_object
    cube.name = "mirrored_cube"
    cube.scale = (-0.06, 0.06, 0.06)
    cube.data.materials.append(materials["white"])
    subdiv = cube.modifiers.new("Subdivision", "SUBSURF")
    subdiv.levels = subdiv.render_levels = 1
    cube.material_slots[0].link = "OBJECT"
    cube.material_slots[0].material = materials["red"]
    cube_mesh = cube.data.name
    bpy.context.view_layer.update()
    _dg = bpy.context.evaluated_depsgraph_get()
    _ev = cube.evaluated_get(_dg)
    cube_tris = world_triangles(cube, _ev.to_mesh())
    _ev.to_mesh_clear()
    check(len(cube_tris) == 48, f"the subdivided cube has {len(cube_tris)} triangles")

# The camera of data/cornell/cornell.json: eye (278, 273, -800) mm looking along +z (Blender -y),
# fov 39.3077 degrees (a square frame: both axes).
cam_data = bpy.data.cameras.new("main")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle_y = math.radians(39.3077)
cam = bpy.data.objects.new("main", cam_data)
cam.location = to_blender((278.0, 273.0, -800.0))
cam.rotation_euler = (math.radians(90.0), 0.0, math.radians(180.0))  # looks along -Y, up +Z
scene.collection.objects.link(cam)
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = W, H, 100
world = bpy.data.worlds.new("black")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
scene.world = world

# --- the bake: the add-on's own, through the CLI -------------------------------------------------
prefs = bpy.context.preferences.addons["vdb_bake_addon"].preferences
settings = scene.vdb_bake
prefs.executable, prefs.use_module, prefs.module_dir = vdb_bake, False, ""
settings.resolution, settings.photons, settings.seed = RESOLUTION, PHOTONS, 1
settings.output = os.path.join(work, "bake.vdb")
t0 = time.time()
check(bpy.ops.vdb_bake.bake() == {"FINISHED"}, f"the add-on's bake failed: {settings.status}")
print(f"baked {settings.output} in {time.time() - t0:.1f} s")
volume = next(o for o in scene.objects if o.type == "VOLUME")
volume.hide_render = True
scene_file = os.path.join(work, "bake_scene.json")
check(os.path.isfile(scene_file), "the bake's scene file")


# --- refusals: one line each, nothing changed ----------------------------------------------------
def state():
    return ({ob.name: (ob.data.name, tuple(s.material.name for s in ob.material_slots)) for ob in box},
            sorted(m.name for m in bpy.data.meshes), sorted(m.name for m in bpy.data.materials))


before = state()


def refused(message, **kw):
    try:
        bpy.ops.vdb_bake.light_meshes(**kw)
        check(False, f"not refused: {message}")
    except RuntimeError as e:
        lines = [l for l in str(e).strip().splitlines() if l.strip()]
        check(len(lines) == 1 and lines[0] == "Error: " + message, f"{str(e)!r}, want {message!r}")
    check(state() == before, f"a refused run ({message}) changed the scene")


version = f"{sys.version_info[0]}.{sys.version_info[1]}"
check("vdb_bake" not in sys.modules, "the module was loaded before the refusals")
refused(f"the vdb_bake Python module is not importable in Blender's Python {version}: set the Python "
        "module folder in the add-on's preferences to BUILD/python of a vdb_bake build made for "
        f"Python {version}")
empty = os.path.join(work, "no_module_here")
os.makedirs(empty, exist_ok=True)
prefs.module_dir = empty
refused(f"Python module folder: {empty} has no vdb_bake module for Blender's Python {version} "
        f"(vdb_bake{importlib.machinery.EXTENSION_SUFFIXES[0]}; BUILD/python of "
        "a vdb_bake build)")
prefs.module_dir = module_dir
missing = os.path.join(work, "missing.vdb")
refused(f"{missing}: no such file (bake the scene first, or pick its bake)", filepath=missing)
other = os.path.join(work, "other_scene.vdb")
subprocess.run([vdb_bake, "bake", os.path.join(repo, "data/cornell/cornell.json"), "-o", other,
                "--resolution", "16", "--photons", "10000", "--quiet"], check=True)
refused(f"vdb_bake: error: {other}: not a bake of this scene as it is now (baked from another scene, "
        "or before the scene changed); bake it again, or pick its bake", filepath=other)

# --- refine=False: the triangulated meshes as they are ---------------------------------------------
check(bpy.ops.vdb_bake.light_meshes(refine=False) == {"FINISHED"}, settings.status)
check(cube is None or len(cube.data.polygons) == 48, f"the cube unrefined: {cube and len(cube.data.polygons)} triangles")
for ob in box:
    check(len(ob.data.polygons) == input_triangles[ob.name],
          f"{ob.name}: {len(ob.data.polygons)} triangles unrefined, want {input_triangles[ob.name]}")

# --- the settings reach the module: the panel's triangle cap, the operator's tolerance ---------------
settings.light_max_triangles = 500
check(bpy.ops.vdb_bake.light_meshes() == {"FINISHED"}, settings.status)
capped = {ob.name: len(ob.data.polygons) for ob in box}
check(all(input_triangles[n] <= t <= 500 for n, t in capped.items()) and max(capped.values()) > 250,
      f"the panel's triangle cap 500: {capped}")
settings.light_max_triangles = 0
check(bpy.ops.vdb_bake.light_meshes(tolerance=0.5) == {"FINISHED"}, settings.status)
coarse = sum(len(ob.data.polygons) for ob in box)

# --- the light on the meshes (a later run: from the originals again) -----------------------------
t0 = time.time()
check(bpy.ops.vdb_bake.light_meshes() == {"FINISHED"}, settings.status)
t_light = time.time() - t0
print(settings.status, f"({t_light:.1f} s)")
refined = 0
for ob in box:
    me = ob.data
    attr = me.color_attributes.get(mesh_light.LIGHT_ATTRIBUTE)
    check(attr is not None, f"{ob.name}: no {mesh_light.LIGHT_ATTRIBUTE} attribute")
    check(attr.data_type == "FLOAT_COLOR" and attr.domain == "CORNER", (ob.name, attr.data_type, attr.domain))
    check(me.name == ob.name + " (vdb_bake)", me.name)
    original = bpy.data.meshes.get(ob[mesh_light.ORIGINAL_MESH])
    check(original is not None and original.use_fake_user and original.name == before[0][ob.name][0],
          f"{ob.name}: original mesh {ob.get(mesh_light.ORIGINAL_MESH)}")
    check(all(s.material.name.endswith(" (vdb_bake)") for s in ob.material_slots), f"{ob.name}: materials")
    smooth = {p.use_smooth for p in original.polygons}
    check({p.use_smooth for p in me.polygons} == smooth, f"{ob.name}: smooth/flat not kept ({smooth})")
    col = np.empty(len(attr.data) * 4, np.float32)
    attr.data.foreach_get("color", col)
    check(np.all(np.isfinite(col)) and col.reshape(-1, 4)[:, :3].max() > 0, f"{ob.name}: light {col[:12]}")
    refined += len(me.polygons)
    print(f"  {ob.name}: {input_triangles[ob.name]} -> {len(me.polygons)} triangles")
check(refined > sum(input_triangles.values()), "nothing refined")
check(coarse < refined, f"tolerance 0.5 gave {coarse} triangles, the default {refined}")
print(f"  triangles: cap 500 {capped}; tolerance 0.5: {coarse}; the default: {refined}")
# The mirrored, subdivided cube: its new mesh is the evaluated one (the modifier turned off, not
# applied twice), wound as before in world space (same signed volume: outward faces stay
# outward), the object-linked slot holding the variant, the mesh's slot too.
if cube is not None:
    cm = cube.data
    check(cm.name == "mirrored_cube (vdb_bake)" and cm.color_attributes.get(mesh_light.LIGHT_ATTRIBUTE),
          f"the cube's mesh {cm.name}")
    check(not subdiv.show_viewport and not subdiv.show_render, "the cube's modifier is still on")
    new_tris = world_triangles(cube, cm)
    check(abs(signed_volume(new_tris) - signed_volume(cube_tris)) < 1e-3 * abs(signed_volume(cube_tris)),
          f"the cube's volume {signed_volume(new_tris)} (winding), want {signed_volume(cube_tris)}")
    check(np.abs(new_tris.reshape(-1, 3).min(0) - cube_tris.reshape(-1, 3).min(0)).max() < 1e-5 and
          np.abs(new_tris.reshape(-1, 3).max(0) - cube_tris.reshape(-1, 3).max(0)).max() < 1e-5,
          "the cube's new mesh is not where its evaluated mesh was")
    check(cube.material_slots[0].link == "OBJECT" and cube.material_slots[0].material.name == "red (vdb_bake)"
          and cm.materials[0].name == "white (vdb_bake)", "the cube's material slots")
floor = bpy.data.objects["floor"].data
check("UVMap" in floor.uv_layers, "the floor's UV map was not carried over")
uvs = np.empty(len(floor.loops) * 2, np.float32)
floor.uv_layers["UVMap"].data.foreach_get("uv", uvs)
co = np.empty(len(floor.vertices) * 3, np.float32)
floor.vertices.foreach_get("co", co)
corner_vertex = np.empty(len(floor.loops), np.int32)
floor.loops.foreach_get("vertex_index", corner_vertex)
xy = co.reshape(-1, 3)[corner_vertex, :2]
want = np.stack([xy[:, 0] / 0.5528, (xy[:, 1] + 0.5592) / 0.5592], axis=1)
# The floor's UVs are linear in position, so interpolated ones are that same linear map.
check(np.abs(uvs.reshape(-1, 2) - want).max() < 1e-4, f"floor UVs off by {np.abs(uvs.reshape(-1, 2) - want).max()}")
orphans = [m.name for m in bpy.data.meshes if m.users == 0 and not m.use_fake_user]
check(not orphans, f"the first run's meshes stayed: {orphans}")

# --- Cycles: the light materials alone -------------------------------------------------------------
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.cycles.use_adaptive_sampling = False
scene.cycles.use_denoising = False
scene.cycles.max_bounces = 0
scene.cycles.seed = 1
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
blender_exr = os.path.join(work, "cycles.exr")
scene.render.filepath = blender_exr
t0 = time.time()
bpy.ops.render.render(write_still=True)
print(f"Cycles {W} x {H}, 16 samples: {time.time() - t0:.1f} s")
direct_exr = os.path.join(work, "direct.exr")
subprocess.run([vdb_bake, "render", scene_file, "--cache", settings.output, "--mode", "direct",
                "--filter", "trilinear", "--width", str(W), "--height", str(H), "--spp", "16",
                "-o", direct_exr, "--quiet"], check=True)


def load(path):
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], dtype=np.float64).reshape(img.size[1], img.size[0], 4)[::-1]
    bpy.data.images.remove(img)
    return 0.2126 * px[..., 0] + 0.7152 * px[..., 1] + 0.0722 * px[..., 2]  # row 0 = top


a, b = load(blender_exr), load(direct_exr)
check(a.shape == b.shape == (H, W), (a.shape, b.shape))
floor_lum = 0.25 * b.mean()
worst, worst_at = 0.0, None
measured = []
for r in range(4):
    row = []
    for c in range(4):
        ra = a[r * H // 4:(r + 1) * H // 4, c * W // 4:(c + 1) * W // 4].mean()
        rb = b[r * H // 4:(r + 1) * H // 4, c * W // 4:(c + 1) * W // 4].mean()
        d = abs(ra - rb) / max(rb, floor_lum)
        row.append(ra / rb if rb > 0 else float("inf"))
        measured.append(f"{100 * d:.2f}" + ("*" if rb < floor_lum else ""))
        if d > worst:
            worst, worst_at = d, (r, c)
    print("regions (Cycles / direct):", " ".join(f"{x:.4f}" for x in row))
print("regions |Cycles - direct| / max(direct, floor), % (* = below the floor):", " ".join(measured))
print(f"frame means: Cycles {a.mean():.5g}, direct {b.mean():.5g} W/(sr m^2) (ratio {a.mean() / b.mean():.4f}); "
      f"floor {floor_lum:.4g}; worst region {worst_at}: {100 * worst:.2f} % (limit 5 %)")
check(worst <= 0.05, f"region {worst_at} differs by {100 * worst:.2f} % of max(direct, floor) (> 5 %)")

if picture:  # docs/images/cornell_blender_colors.png: the same frame, larger, as an sRGB PNG
    scene.render.resolution_x = scene.render.resolution_y = 320
    scene.cycles.samples = 32
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_depth = "8"
    scene.render.image_settings.compression = 100
    scene.render.filepath = picture
    bpy.ops.render.render(write_still=True)
    print("wrote", picture)
# A bake of the scene while it carries the light would bake the light materials as emitters.
try:
    bpy.ops.vdb_bake.bake()
    check(False, "a bake of a scene carrying baked light was not refused")
except RuntimeError as e:
    check(str(e).strip().startswith(f"Error: {len(box) + (cube is not None)} objects carry baked light (back_wall, "
                                     "ceiling, floor, ...): Restore original meshes first"), str(e))

# Restore: the original meshes and materials back, the baked meshes gone with their last user.
check(bpy.ops.vdb_bake.restore_meshes() == {"FINISHED"}, "restore")
check({ob.name: (ob.data.name, tuple(s.material.name for s in ob.material_slots)) for ob in box} == before[0],
      "restore did not put the original meshes and materials back")
check(all(mesh_light.ORIGINAL_MESH not in ob for ob in box), "restore left the objects' marks")
check(cube is None or cube.data.name == cube_mesh and subdiv.show_viewport and subdiv.show_render and
      cube.material_slots[0].material.name == "red", "restore: the cube's mesh, modifier or material")
print(f"blender mesh light: {refined} triangles on {len(box)} objects; Cycles of the light materials vs "
      f"vdb_bake direct: worst of 4 x 4 regions {100 * worst:.2f} %; {time.time() - t_start:.0f} s")
