"""The Blender add-on (tools/blender/vdb_bake_addon), end to end in bpy (Blender as a python
module: 4.5 LTS, ctest clients.blender_addon, and 5.x, clients.blender_addon_bpy5): installed from
its zip, on a scene built here, both operators, and a Cycles frame of the imported bake compared
with vdb_bake's own render of the same bake from the same camera.

Usage (the bpy venv's python; tests/integration/run_blender_addon.sh):
    blender_addon_test.py WORK_DIR VDB_BAKE_EXECUTABLE [PYTHON_MODULE_DIR]
With PYTHON_MODULE_DIR (BUILD/python) the add-on also bakes through the Python module, when that
holds one for Blender's Python; when it does not (the module is built for 3.11, Blender 5.1 and
later run 3.13), the test checks that the add-on refuses the folder and says it baked with the CLI.

The scene: a closed 4 x 4 x 3 m room (red left wall, green right wall, white elsewhere) lit by an
emissive 1 x 1 m ceiling panel and a point light (LIGHTS, below: one line per light, written
by the add-on's scene writer into NAME_scene.json), and a camera looking at the back wall that
does not see the panel.

The comparison. Blender renders only the imported volume (room meshes hidden, no lights, black
world, no bounces): what it shows is the add-on's material reading the bake's `emission` grid.
`vdb_bake render --mode direct --cache` shows albedo/pi x the cached irradiance at each primary
hit, the same quantity. Both frames are 64 x 64 linear EXR from the same camera. Tolerances
(the issue's round-trip figures, fixed before this test was first run):
  * mean luminance within 5 %;
  * each region of a 4 x 4 grid within 10 %: the documented differences of the volume view are
    2-5 % darker at grazing angles (a ray stops in the front half of the one-voxel shell) and a
    voxel-wide blend at the room's edges, where a voxel averages two walls;
  * the back wall seen face-on (the central 2 x 2 regions) within 3 %: face-on the recipe was
    measured within 0.1 % of vdb_bake's direct view (docs/USER_GUIDE.md); what is left is the
    two renderers' own sampling noise at 16 samples per pixel.
The transform is checked exactly before that (object matrix against the scene's voxel (0,0,0)):
the image comparison alone would not catch a missing half-voxel shift (tried: it moves the worst
region from 4.2 % to 6.8 %, inside 10 %), while a wrong grid (the albedo `color`, also refused
by name above), a wrong emission strength (a factor k or density_value) or a wrong axis fails it.

Around that, what the operators refuse, each with its one-line message (issue #28's sweeps):
bake settings (bake file, Extra arguments such as --help, the Python module folder), a process
that exits 0 without writing the bake (the last bake and its scene export stay as they were, a
folder the bake made goes), and imports of metadata of the wrong type or out of Blender's float
range, unlit caches and caches vdb_bake's own check refuses (through the executable and the module).
"""
import ctypes
import json
import importlib.machinery
import math
import struct
import tempfile
import time
import os
import subprocess
import sys

import bpy
import numpy as np
from mathutils import Vector

work, vdb_bake = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
here = os.path.dirname(os.path.abspath(__file__))
repo = os.path.dirname(os.path.dirname(here))
os.makedirs(work, exist_ok=True)

LIGHTS = [
    ("POINT", (0.8, -0.6, 2.2), 100.0),  # a point_lights[] entry of the scene file
]


def check(cond, msg):
    if not cond:
        print(f"FAIL: {msg}", file=sys.stderr)
        sys.exit(1)


# --- the add-on, installed from its zip ---------------------------------------------------------
zip_path = os.path.join(work, "vdb_bake_addon.zip")
subprocess.run([sys.executable, os.path.join(repo, "tools/blender/make_addon_zip.py"), zip_path],
               check=True)
bpy.ops.wm.read_factory_settings(use_empty=True)
check(bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True) == {"FINISHED"},
      "addon_install")
check(bpy.ops.preferences.addon_enable(module="vdb_bake_addon") == {"FINISHED"}, "addon_enable")
installed = os.path.join(os.environ["BLENDER_USER_SCRIPTS"], "addons", "vdb_bake_addon")
check(os.path.isfile(os.path.join(installed, "__init__.py")), f"not installed in {installed}")
check(hasattr(bpy.ops.vdb_bake, "bake") and hasattr(bpy.ops.vdb_bake, "import_bake"), "operators")
import vdb_bake_addon  # noqa: E402  (installed just above)
from vdb_bake_addon.bake_process import BakeProcess  # noqa: E402
from vdb_bake_addon.vdb_meta import read_file_metadata  # noqa: E402
from vdb_bake_addon.volume_import import BakeImportError, radiance_grid  # noqa: E402

# --- which grid holds the light: `emission` (cache_format 2), else the old colour grid ---------
new_grids = {"density", "emission", "color", "irradiance"}
check(radiance_grid({"emission_grid": "emission", "color_grid": "color"}, new_grids) == "emission", "new")
check(radiance_grid({"color_grid": "Cd"}, {"density", "Cd", "albedo"}) == "Cd", "cache_format 1")
try:  # an unlit voxelize output of cache_format 1 has color_grid "" (no colour grids)
    radiance_grid({"color_grid": ""}, {"density", "irradiance"})
    check(False, "a file without a radiance grid was accepted")
except BakeImportError as e:
    check(str(e).startswith("no baked radiance grid"), str(e))

# --- progress parsing, on vdb_bake's own line formats (deterministic, unlike a real bake's) ----
fake = BakeProcess(["sh", "-c",
                    "echo 'vdb_bake: stage voxelize: 0.1 s (RSS 1 MiB)' >&2; "
                    "echo 'photons: 40% (ETA 3.0s)' >&2; echo 'photons: 90% (ETA 0.4s)' >&2; "
                    "echo 'photons: done in 4.2s' >&2; echo '  wrote x.vdb'"])
while fake.poll():
    pass
check(fake.returncode == 0 and fake.error is None, (fake.returncode, fake.error))
want = [0.08, 0.08 + 0.87 * 0.4, 0.08 + 0.87 * 0.9, 0.95, 1.0]
check(len(fake.fractions) == len(want) and all(abs(a - b) < 1e-9 for a, b in zip(fake.fractions, want)),
      f"progress {fake.fractions}, want {want}")
check(fake.stdout_lines == ["  wrote x.vdb"], fake.stdout_lines)
fail = BakeProcess(["sh", "-c", "echo 'photons: 10% (ETA 1s)' >&2; "
                                "echo 'vdb_bake: error: --photons: must be >= 1' >&2; exit 2"])
while fail.poll():
    pass
check(fail.returncode == 2 and fail.error == "vdb_bake: error: --photons: must be >= 1", fail.error)

# --- the scene ----------------------------------------------------------------------------------
scene = bpy.context.scene


def material(name, rgb, emission=None):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    if emission:
        bsdf.inputs["Emission Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        bsdf.inputs["Emission Strength"].default_value = emission
    return m


def quad(name, corners, mat):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([Vector(c) for c in corners], [], [(0, 1, 2, 3)])
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


white, red, green = (material("white", (0.7, 0.7, 0.7)), material("red", (0.7, 0.1, 0.1)),
                     material("green", (0.1, 0.7, 0.1)))
X, Y, Z = 2.0, 2.0, 3.0
room = [
    quad("floor", [(-X, -Y, 0), (X, -Y, 0), (X, Y, 0), (-X, Y, 0)], white),
    quad("ceiling", [(-X, -Y, Z), (-X, Y, Z), (X, Y, Z), (X, -Y, Z)], white),
    quad("back", [(-X, Y, 0), (X, Y, 0), (X, Y, Z), (-X, Y, Z)], white),
    quad("front", [(-X, -Y, 0), (-X, -Y, Z), (X, -Y, Z), (X, -Y, 0)], white),
    quad("left", [(-X, -Y, 0), (-X, Y, 0), (-X, Y, Z), (-X, -Y, Z)], red),
    quad("right", [(X, -Y, 0), (X, -Y, Z), (X, Y, Z), (X, Y, 0)], green),
    quad("panel", [(-0.5, -0.5, Z - 0.01), (-0.5, 0.5, Z - 0.01), (0.5, 0.5, Z - 0.01),
                   (0.5, -0.5, Z - 0.01)], material("panel", (0.0, 0.0, 0.0), emission=5.0)),
]
for kind, location, watts in LIGHTS:
    data = bpy.data.lights.new(kind.lower(), kind)
    data.energy = watts
    light = bpy.data.objects.new(kind.lower(), data)
    light.location = location
    scene.collection.objects.link(light)
cam_data = bpy.data.cameras.new("camera")
cam_data.sensor_fit = "VERTICAL"
cam_data.angle_y = math.radians(60.0)
cam = bpy.data.objects.new("camera", cam_data)
cam.location = (0.0, -1.9, 1.2)
cam.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # looks along +Y, up +Z
scene.collection.objects.link(cam)
scene.camera = cam

# --- operator 1: bake (write the scene file, vdb_bake bake, import) ------------------------------
prefs = bpy.context.preferences.addons["vdb_bake_addon"].preferences
settings = scene.vdb_bake
settings.resolution, settings.photons, settings.seed = 48, 1000000, 3
settings.output = os.path.join(work, "bake.vdb")
prefs.executable = os.path.join(work, "no_such_vdb_bake")
try:
    bpy.ops.vdb_bake.bake()
    check(False, "a missing executable was not refused")
except RuntimeError as e:
    check("vdb_bake executable not found: set it in the add-on's preferences" in str(e), str(e))
prefs.executable = vdb_bake
settings.extra_args = "--photons-typo 3"
try:
    bpy.ops.vdb_bake.bake()
    check(False, "vdb_bake's refusal was not reported")
except RuntimeError as e:
    check("vdb_bake: error: The following argument was not expected: --photons-typo" in str(e)
          or "--photons-typo" in str(e), str(e))
check(not os.path.exists(settings.output), "a failed bake left a file")
# Nor its scene file and folder (issue #28's closing sweep: every refusal left the scene export).
scene_export = os.path.join(work, "bake_scene.json")
check(not os.path.exists(scene_export), "a failed bake left its scene file")
check(not os.path.exists(os.path.join(work, "bake_scene")), "a failed bake left its scene folder")
settings.extra_args = ""


def refused(message):
    """The bake's one-line report (bpy raises it as "Error: ..." in background mode), no file,
    and the panel's status says it (it kept the last bake's status when refused up front)."""
    before = sorted(os.listdir(work))
    try:
        bpy.ops.vdb_bake.bake()
        check(False, f"not refused: {message}")
    except RuntimeError as e:
        lines = [l for l in str(e).strip().splitlines() if l.strip()]
        check(len(lines) == 1 and lines[0] == "Error: " + message, str(e))
    check(sorted(os.listdir(work)) == before, f"a refusal left {set(os.listdir(work)) - set(before)}")
    check(settings.status in ("refused: " + message, "failed: " + message), f"panel status {settings.status!r}")


# Refused before anything is exported, one line each (the export stayed behind, a folder under a
# file gave a Python traceback, a cleared field baked to the default path, and the export replaced
# a file of that name that was the user's).
settings.output = ""
refused("Bake file: empty (give a .vdb path; // = next to the .blend)")
settings.output = os.path.join(work, "bake.png")
refused(f"Bake file: {settings.output} must end in .vdb (the bake is an OpenVDB file)")
with open(os.path.join(work, "afile"), "w") as f:
    f.write("x")
settings.output = os.path.join(work, "afile", "b.vdb")
refused(f"Bake file: {os.path.join(work, 'afile')} is a file, not a folder")
settings.output = os.path.join(work, "afile", "sub", "b.vdb")
refused(f"Bake file: cannot create the folder {os.path.join(work, 'afile', 'sub')}: Not a directory")
with open(os.path.join(work, "mine_scene.json"), "w") as f:
    f.write("the user's own file")
settings.output = os.path.join(work, "mine.vdb")
refused(f"{os.path.join(work, 'mine_scene.json')}: exists and is not the scene export of mine.vdb; the add-on "
        "exports the scene there: move it or choose another bake file")
check(open(os.path.join(work, "mine_scene.json")).read() == "the user's own file", "the user's file was replaced")
os.remove(os.path.join(work, "mine_scene.json"))
# The folder of the scene's meshes likewise: a folder of that name that no bake wrote is the user's.
os.makedirs(os.path.join(work, "mine_scene"))
with open(os.path.join(work, "mine_scene", "keep.txt"), "w") as f:
    f.write("the user's own file")
refused(f"{os.path.join(work, 'mine_scene')}: exists and is not the scene export of mine.vdb; the add-on "
        "writes the scene's meshes there: move it or choose another bake file")
check(open(os.path.join(work, "mine_scene", "keep.txt")).read() == "the user's own file", "the user's folder was touched")
os.remove(os.path.join(work, "mine_scene", "keep.txt"))
os.rmdir(os.path.join(work, "mine_scene"))
os.remove(os.path.join(work, "afile"))
settings.output = os.path.join(work, "bake.vdb")

# Extra arguments with which vdb_bake prints and exits 0 without baking (issue #28's sweep 18:
# `--help` reported "baked bake.vdb" over the last bake's file), and what shlex cannot split.
for args, message in [
        ("--help", "Extra arguments: --help makes vdb_bake print its help and exit without baking "
                   "(the options: `vdb_bake bake --help`)"),
        ("--max-depth 5 -h", "Extra arguments: -h makes vdb_bake print its help and exit without baking "
                        "(the options: `vdb_bake bake --help`)"),
        ("--version", "Extra arguments: --version is not a bake option (`vdb_bake --version` prints "
                      "the version and exits)"),
        ("--stats 'a b.json", "Extra arguments: no closing quotation in: --stats 'a b.json")]:
    settings.extra_args = args
    refused(message)
# Options the add-on gives itself, given again (sweep 19: vdb_bake said "--resolution: At Most 1
# required but received 2", naming no setting), and an output over a file the scene is made of
# (sweep 19: `--stats scene.blend` replaced the open .blend with JSON, exit 0 and "baked"; the
# CLI sees only the scene file the add-on writes, so it cannot know the .blend or the original
# images).
for args, message in [
        ("--resolution 12", "Extra arguments: --resolution is the panel's Resolution"),
        ("--photons=100", "Extra arguments: --photons is the panel's Photons"),
        ("--quiet", "Extra arguments: --quiet excludes --verbose, with which the add-on reads the bake's progress"),
        ("-o x.vdb", "Extra arguments: -o is the panel's Bake file")]:
    settings.extra_args = args
    refused(message)
blend_dir = os.path.join(work, "blend")  # outside the listings refused() compares
os.makedirs(blend_dir)
blend = os.path.join(blend_dir, "scene.blend")
bpy.ops.wm.save_as_mainfile(filepath=blend)
texture = os.path.join(blend_dir, "tex.png")
pixels = bpy.data.images.new("tex", 2, 2)
pixels.filepath_raw = texture
pixels.file_format = "PNG"
pixels.save()
blend_bytes, texture_bytes = open(blend, "rb").read(), open(texture, "rb").read()
for args, message in [
        (f"--stats {blend}", f"Extra arguments: --stats {blend} would replace the open .blend"),
        (f"--dump-photons={texture}", f"Extra arguments: --dump-photons {texture} would replace the image tex"),
        (f"--stats {os.path.relpath(texture, work)}",  # relative: from the bake file's folder
         f"Extra arguments: --stats {texture} would replace the image tex")]:
    settings.extra_args = args
    refused(message)
check(open(blend, "rb").read() == blend_bytes and open(texture, "rb").read() == texture_bytes,
      "a refused bake changed the .blend or the image")
bpy.data.images.remove(pixels)
# Any data-block's file (sweep 19's check: a font, a sound, an imported bake's .vdb were replaced):
# here a text and a volume.
notes = os.path.join(blend_dir, "notes.txt")
with open(notes, "w") as f:
    f.write("the user's notes\n")
text = bpy.data.texts.load(notes)
volume_file = os.path.join(blend_dir, "old.vdb")
with open(volume_file, "wb") as f:
    f.write(b"an earlier bake")
volume = bpy.data.volumes.new("old")
volume.filepath = volume_file
for args, message in [
        (f"--stats {notes}", f"Extra arguments: --stats {notes} would replace the text notes.txt"),
        (f"--dump-photons {volume_file}", f"Extra arguments: --dump-photons {volume_file} would replace the volume old")]:
    settings.extra_args = args
    refused(message)
check(open(notes).read() == "the user's notes\n" and open(volume_file, "rb").read() == b"an earlier bake",
      "a refused bake changed the text or the volume's file")
# Every frame of a sequence and every UDIM tile, and a path through a folder symlink (the final
# check of sweep 19: frame 2, tile 1002 and `sym/../scene.blend` were replaced).
frames = []
for name in ("seq.0001.png", "seq.0002.png", "tile.1001.png", "tile.1002.png"):
    frames.append(os.path.join(blend_dir, name))
    with open(frames[-1], "wb") as f:
        f.write(texture_bytes)
seq = bpy.data.images.load(frames[0])
seq.source = "SEQUENCE"
tiles = bpy.data.images.load(frames[2])
tiles.source = "TILED"
tiles.filepath = os.path.join(blend_dir, "tile.<UDIM>.png")
os.makedirs(os.path.join(blend_dir, "sub"))
os.symlink(os.path.join(blend_dir, "sub"), os.path.join(work, "sym"))
for args, message in [
        (f"--stats {frames[1]}", f"Extra arguments: --stats {frames[1]} would replace the image seq.0001.png"),
        (f"--stats={frames[3]}", f"Extra arguments: --stats {frames[3]} would replace the image tile.1001.png"),
        ("--stats sym/../scene.blend", f"Extra arguments: --stats {blend} would replace the open .blend")]:
    settings.extra_args = args
    refused(message)
os.remove(os.path.join(work, "sym"))
check(all(open(f, "rb").read() == texture_bytes for f in frames) and open(blend, "rb").read() == blend_bytes,
      "a refused bake changed a frame, a tile or the .blend")
bpy.data.images.remove(seq)
bpy.data.images.remove(tiles)
bpy.data.texts.remove(text)
bpy.data.volumes.remove(volume)
settings.extra_args = ""
# The Python module folder is not ignored when it is wrong (the bake ran the executable instead).
prefs.use_module = True
with open(os.path.join(work, "afile"), "w") as f:
    f.write("x")
for folder, message in [
        (os.path.join(work, "no_such_folder"), f"Python module folder: {os.path.join(work, 'no_such_folder')} does not exist"),
        (os.path.join(work, "afile"), f"Python module folder: {os.path.join(work, 'afile')} is a file, not a folder"),
        (here, f"Python module folder: {here} has no vdb_bake module for Blender's Python "
               f"{sys.version_info[0]}.{sys.version_info[1]} (vdb_bake{importlib.machinery.EXTENSION_SUFFIXES[0]}; "
               "BUILD/python of a vdb_bake build)")]:
    prefs.module_dir = folder
    refused(message)
prefs.module_dir = ""
os.remove(os.path.join(work, "afile"))
check("vdb_bake" not in sys.modules, "a refused module folder was imported")

# An executable that exits 0 without writing the bake is a failure, not "baked": here /bin/true
# and a script that logs its arguments; the folders the bake made for a new bake file go too.
fakes = os.path.join(work, "fakes")  # outside the listings refused() compares
os.makedirs(fakes)


def fake_executable(name, body):
    path = os.path.join(fakes, name)
    with open(path, "w") as f:
        f.write("#!/bin/sh\n" + body + "\n")
    os.chmod(path, 0o755)
    return path


prefs.executable = fake_executable("args", f'printf "%s\\n" "$@" > "{fakes}/args.txt"')
settings.output = os.path.join(work, "new_folder", "sub", "fresh.vdb")
settings.extra_args = "--stats 'a b.json'"  # split as a shell does: one argument "a b.json"
refused(f"vdb_bake exited without writing {settings.output}")
check(open(os.path.join(fakes, "args.txt")).read().splitlines()[-2:] == ["--stats", "a b.json"],
      open(os.path.join(fakes, "args.txt")).read())
settings.extra_args = ""
prefs.executable = "/bin/true"
refused(f"vdb_bake exited without writing {settings.output}")
# Cancelled (Esc: the modal operator's cancel, then discard): no export, no new folder left.
prefs.executable = fake_executable("sleeper", "exec sleep 60")
job = vdb_bake_addon._BakeJob(bpy.context)
check(os.path.isfile(job.scene_file), "the bake job did not write the scene file")
job.process.cancel()
job.discard()
check(not os.path.exists(job.scene_file) and not os.path.exists(job.scene_folder),
      "a cancelled bake left its scene file or folder")
check(not os.path.exists(os.path.join(work, "new_folder")), "a cancelled bake left the folder it made")
prefs.executable = vdb_bake
settings.output = os.path.join(work, "bake.vdb")
# INVOKE_DEFAULT is what the panel's button runs; in background mode (no window, so no timer
# events for the modal path) invoke runs execute, the synchronous path.
result = bpy.ops.vdb_bake.bake("INVOKE_DEFAULT")
check(result == {"FINISHED"}, result)
check(os.path.isfile(settings.output), "no bake written")
check(settings.progress == 1.0 and settings.status.startswith("baked "), (settings.progress, settings.status))
baked = [o for o in scene.objects if o.type == "VOLUME"]
check(len(baked) == 1, [o.name for o in baked])
baked = baked[0]
glb = os.path.join(work, "bake_scene.json")  # the scene file the add-on wrote and baked
check(os.path.isfile(glb), "no scene file written")
check(meta_scene_file := read_file_metadata(settings.output).get("scene_file", ""), "no scene_file metadata")
check(os.path.abspath(meta_scene_file) == glb, (meta_scene_file, glb))
# One OBJ per material in the scene folder, each a mesh of the scene file, with the panel's
# emission and the walls' albedo as Blender's materials have them.
with open(glb) as f:
    scene_json = json.load(f)
check(sorted(os.listdir(os.path.join(work, "bake_scene"))) == ["green.obj", "panel.obj", "red.obj", "white.obj"],
      os.listdir(os.path.join(work, "bake_scene")))
by_file = {m["file"]: m["material"] for m in scene_json["meshes"]}
check(sorted(by_file) == [os.path.join("bake_scene", n) for n in ("green.obj", "panel.obj", "red.obj", "white.obj")],
      sorted(by_file))
check(by_file[os.path.join("bake_scene", "panel.obj")]["emission"] == [5.0, 5.0, 5.0], by_file)
check(abs(by_file[os.path.join("bake_scene", "red.obj")]["albedo"][1] - 0.1) < 1e-6, by_file)
check([l["power"] for l in scene_json["point_lights"]] == [[w] * 3 for _, _, w in LIGHTS], scene_json["point_lights"])

meta = read_file_metadata(settings.output)
check(meta["cache_format"] == 2 and meta["emission_grid"] == "emission", meta.get("cache_format"))
# "Use the Python module" is on, but no vdb_bake module is importable here: the add-on baked with
# the executable (the module's bakes record "python ..." as their command line).
check(prefs.use_module and "vdb_bake" not in sys.modules, "a module was imported for the first bake")
check(meta["command_line"].startswith("vdb_bake bake "), f"not baked by the CLI: {meta['command_line']}")
print(f"blender add-on on Blender {bpy.app.version_string} (Python {sys.version.split()[0]}): "
      f"the first bake ran the executable {vdb_bake} (no module importable)")
check(meta["resolution"] == 48 and meta["photons"] == 1000000 and meta["seed"] == 3, meta["command_line"])
voxel = meta["voxel_size"]
check(abs(voxel - 4.0 / 47.0) < 1e-6, voxel)  # longest axis 4 m (the scene file is in metres), 48 voxels
check(abs(meta["meters_per_unit"] - 1.0) < 1e-12, meta["meters_per_unit"])
check(baked["vdb_bake_radiance_grid"] == "emission", baked["vdb_bake_radiance_grid"])

# A re-bake that fails keeps the last bake and the scene export it was baked from (issue #28's
# sweep: the new export replaced it, so the old .vdb sat beside another scene).
def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


before = {name: read_bytes(os.path.join(work, name)) for name in
          ["bake.vdb", "bake_scene.json"] + [os.path.join("bake_scene", n) for n in
                                             os.listdir(os.path.join(work, "bake_scene"))]}
listing = sorted(os.listdir(work))
bpy.ops.mesh.primitive_cube_add(size=0.25, location=(0.3, 0.3, 0.3))  # the new export differs
settings.extra_args = "--photons-typo 3"
try:
    bpy.ops.vdb_bake.bake()
    check(False, "vdb_bake's refusal of a re-bake was not reported")
except RuntimeError as e:
    check("--photons-typo" in str(e), str(e))
settings.extra_args = ""
check(sorted(os.listdir(work)) == listing, f"a failed re-bake changed {set(os.listdir(work)) ^ set(listing)}")
for name, data in before.items():
    check(read_bytes(os.path.join(work, name)) == data, f"a failed re-bake changed {name}")
# Nor does a re-bake whose process exits 0 without writing the bake (sweep 18: "baked", the old
# .vdb kept and the scene export replaced by the new scene's), or one refused up front.
prefs.executable = "/bin/true"
refused(f"vdb_bake exited without writing {settings.output}")
prefs.executable = vdb_bake
settings.extra_args = "--help"
refused("Extra arguments: --help makes vdb_bake print its help and exit without baking "
        "(the options: `vdb_bake bake --help`)")
settings.extra_args = ""
for name, data in before.items():
    check(read_bytes(os.path.join(work, name)) == data, f"a re-bake that wrote nothing changed {name}")
bpy.data.objects.remove(bpy.context.active_object)

# --- operator 2: import only (a bake made elsewhere) --------------------------------------------
try:
    bpy.ops.vdb_bake.import_bake(filepath=glb)
    check(False, "a glb was imported as a bake")
except RuntimeError as e:
    check(f"{glb}: not an OpenVDB file" in str(e), str(e))
# A NaN scale was read as "from the file" and a directory as "no such file" (issue #28's sweep).
# A scale outside the scene format's range (sweep 19: inf, which Blender keeps as 3.4e38, and 1e30
# imported, and every later glTF export of the scene failed) is refused too.
for kwargs, message in [(dict(filepath=settings.output, meters_per_unit=float("nan")),
                         "Error: Metres per unit: nan is no scale (0: from the file's metadata)"),
                        (dict(filepath=settings.output, meters_per_unit=1e30),
                         "Error: Metres per unit = 1e+30 is outside [1e-06, 1e+06], the range of "
                         "meters_per_unit (micrometre to 1000 km units)"),
                        (dict(filepath=settings.output, meters_per_unit=float("inf")),
                         "Error: Metres per unit = 3.40282e+38 is outside [1e-06, 1e+06], the range of "
                         "meters_per_unit (micrometre to 1000 km units)"),
                        (dict(filepath=work), f"Error: {work}: not a regular file (a directory, device or FIFO)")]:
    try:
        bpy.ops.vdb_bake.import_bake(**kwargs)
        check(False, f"import_bake{kwargs} was accepted")
    except RuntimeError as e:
        check(str(e).strip() == message, str(e))
# The range's own bound, as Blender's float32 keeps it (9.99999997e-07; sweep 19: refused).
objects = set(scene.objects)
check(bpy.ops.vdb_bake.import_bake(filepath=settings.output, meters_per_unit=1e-6) == {"FINISHED"},
      "Metres per unit 1e-6 (the bound) refused")
for o in set(scene.objects) - objects:
    bpy.data.objects.remove(o)
check(bpy.ops.vdb_bake.import_bake(filepath=settings.output) == {"FINISHED"}, "import")
imported = [o for o in scene.objects if o.type == "VOLUME" and o != baked]
check(len(imported) == 1, [o.name for o in imported])
imported = imported[0]
check(imported.matrix_world == baked.matrix_world, (imported.matrix_world, baked.matrix_world))
# The transform: scene (glTF, Y-up) point p -> Blender R_x(90) p, moved back half a voxel.
vol = imported.data
vol.grids.load()
g = {x.name: x for x in vol.grids}
check({"density", "emission", "color"} <= set(g), sorted(g))
origin_scene = Vector(g["density"].matrix_object.col[3][:3])  # voxel (0,0,0) centre, glTF space
h = 0.5 * voxel
want = Vector((origin_scene.x - h, -(origin_scene.z - h), origin_scene.y - h))
got = imported.matrix_world @ origin_scene
check((got - want).length < 1e-5, (got, want))
# Voxel (0,0,0) is centred on the glTF bbox minimum (-2, 0, -2), the room's corner (-2, +2, 0)
# in Blender, and drawn half a voxel back along each glTF axis: Blender (-h, +h, -h).
check((want - Vector((-2.0 - h, 2.0 + h, 0.0 - h))).length < 1e-4, want)
mat = vol.materials[0]
pv = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeVolumePrincipled")
attr = next(n for n in mat.node_tree.nodes if n.bl_idname == "ShaderNodeAttribute")
check(attr.attribute_name == "emission", attr.attribute_name)
check(abs(pv.inputs["Emission Strength"].default_value - 2.0 * meta["density_value"]) < 1e-4, "strength")

# --- what the import refuses: one line naming the file and the key, no volume left -------------
def import_refused(path, message):
    volumes, objects = len(bpy.data.volumes), len(scene.objects)
    try:
        bpy.ops.vdb_bake.import_bake(filepath=path)
        check(False, f"imported, not refused: {message}")
    except RuntimeError as e:
        lines = [l for l in str(e).strip().splitlines() if l.strip()]
        check(len(lines) == 1 and lines[0] == "Error: " + message, str(e))
    check(len(bpy.data.volumes) == volumes and len(scene.objects) == objects, "a refused import left a volume")


def metadata_entries(data):
    """The file metadata of a .vdb (vdb_meta.py's layout): [(name, type, raw)], and its end."""
    o = 12 + 8 + 1 + 36
    (count,) = struct.unpack_from("<i", data, o)
    o += 4
    entries = []
    for _ in range(count):
        fields = []
        for _ in range(3):
            (n,) = struct.unpack_from("<I", data, o)
            fields.append(data[o + 4:o + 4 + n])
            o += 4 + n
        entries.append([fields[0].decode(), fields[1].decode(), fields[2]])
    return entries, o


def with_metadata(name, **changes):
    """A copy of the bake with file metadata changed (key=(type, raw bytes), or None: removed).
    The grid descriptors after the metadata hold absolute offsets: command_line is shortened or
    padded so that the metadata keeps its size."""
    data = read_bytes(settings.output)
    entries, end = metadata_entries(data)
    out = [[n, *changes[n]] if n in changes else [n, t, r] for n, t, r in entries if changes.get(n, 1) is not None]
    out += [[n, *c] for n, c in changes.items() if c is not None and n not in {e[0] for e in entries}]
    size = 4 + sum(12 + len(n.encode()) + len(t.encode()) + len(r) for n, t, r in out)
    delta = size - (end - 57)
    line = next(e for e in out if e[0] == "command_line")
    check(len(line[2]) > delta, "command_line too short to keep the layout")
    line[2] = line[2][:len(line[2]) - delta] if delta > 0 else line[2] + b" " * -delta
    meta_bytes = struct.pack("<i", len(out)) + b"".join(
        struct.pack("<I", len(n)) + n.encode() + struct.pack("<I", len(t)) + t.encode() + struct.pack("<I", len(r)) + r
        for n, t, r in out)
    path = os.path.join(work, name)
    with open(path, "wb") as f:
        f.write(data[:57] + meta_bytes + data[end:])
    check(len(read_bytes(path)) == len(data), "the layout moved")
    return path


def as_double(v):
    return ("double", struct.pack("<d", v))


def as_float(v):
    return ("float", struct.pack("<f", v))


def as_string(v):
    return ("string", v.encode())


def float32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


# Metadata of the wrong type (sweep 18: a Python traceback from float()).
for key, value, kind in [("voxel_size", as_string("abc"), "string"),
                         ("voxel_size", ("vec3d", struct.pack("<3d", 0.1, 0.1, 0.1)), "vec3d"),
                         ("density_value", as_string("x"), "string"),
                         ("meters_per_unit", as_string("one"), "string"),
                         ("photons", as_double(5.0), "double")]:
    p = with_metadata(f"meta_{key}_{kind}.vdb", **{key: value})
    import_refused(p, f"{p}: metadata {key} has type {kind}, not "
                      + ("a whole number" if key == "photons" else "a number"))
    os.remove(p)
# Values finite in double but not in Blender's float32, or not positive (sweep 18: NaN, -5 and inf
# emission strengths, a 1e300 scale imported as inf).
for key, value, shown, why in [
        ("density_value", as_float(float("nan")), "nan", "is not a positive finite number"),
        ("density_value", as_float(-5.0), "-5.0", "is not a positive finite number"),
        ("density_value", as_float(float("inf")), "inf", "is not a positive finite number"),
        ("density_value", as_float(0.0), "0.0", "is not a positive finite number"),
        ("meters_per_unit", as_double(1e300), "1e+300", "is outside Blender's float range (1.2e-38 to 3.4e+38)"),
        ("meters_per_unit", as_double(1e-300), "1e-300", "is outside Blender's float range (1.2e-38 to 3.4e+38)"),
        ("voxel_size", as_double(1e300), "1e+300", "is outside Blender's float range (1.2e-38 to 3.4e+38)"),
        ("voxel_size", as_double(float("inf")), "inf", "is not a positive finite number")]:
    p = with_metadata(f"meta_{key}_{shown}.vdb", **{key: value})
    import_refused(p, f"{p}: metadata {key} = {shown} {why}")
    os.remove(p)
p = with_metadata("meta_mpu_range.vdb", meters_per_unit=as_double(1e7))
import_refused(p, f"{p}: metadata meters_per_unit = 1e+07 is outside [1e-06, 1e+06], the range of "
                  "meters_per_unit (micrometre to 1000 km units)")
os.remove(p)
p = with_metadata("meta_far.vdb", voxel_size=as_double(1e38), meters_per_unit=as_double(10.0))
import_refused(p, f"{p}: metadata voxel_size = 1e+38 at meters_per_unit 10.0 puts the volume outside "
                  "Blender's float range")
os.remove(p)
p = with_metadata("meta_bright.vdb", density_value=as_float(2e38))
import_refused(p, f"{p}: metadata density_value = {float32(2e38)} makes the emission strength overflow "
                  "Blender's float range")
os.remove(p)
# An unlit `vdb_bake voxelize` output (photons 0; sweep 18: imported as a black volume) is refused
# as `vdb_bake render --cache` refuses it, in cache_format 2 and as format 1 (no cache_format, no
# emission_grid: the radiance in the colour grid).
unlit = os.path.join(work, "unlit.vdb")
subprocess.run([vdb_bake, "voxelize", glb, "-o", unlit, "--resolution", "8", "--quiet"], check=True)
check(read_file_metadata(unlit)["photons"] == 0, "voxelize wrote photons")
unlit_message = "an unlit cache (voxelized, no photons traced); bake it with `vdb_bake bake`"
import_refused(unlit, f"{unlit}: {unlit_message}")
os.remove(unlit)
p = with_metadata("unlit_format1.vdb", photons=("int64", struct.pack("<q", 0)), cache_format=None,
                  emission_grid=None)
check("cache_format" not in read_file_metadata(p), "still cache_format 2")
import_refused(p, f"{p}: {unlit_message}")
os.remove(p)


# Corrupt caches that vdb_bake refuses are refused with vdb_bake's own line (sweep 18: imported).
def cli_refusal(path, accepted_ok=False):
    """The last line `vdb_bake inspect` prints refusing @path (None when it accepts it and
    @accepted_ok)."""
    r = subprocess.run([vdb_bake, "inspect", path], capture_output=True, text=True)
    if r.returncode == 0 and accepted_ok:
        return None
    check(r.returncode != 0, f"vdb_bake inspect accepted {path}")
    return [l for l in r.stderr.splitlines() if l.strip()][-1]


def grid_blocks(data):
    """Grid name -> (its block's first byte, its end), from the grid descriptors."""
    entries, o = metadata_entries(data)
    (count,) = struct.unpack_from("<I", data, o)
    o += 4
    out = {}
    for _ in range(count):
        names = []
        for _ in range(3):
            (n,) = struct.unpack_from("<I", data, o)
            names.append(data[o + 4:o + 4 + n].decode())
            o += 4 + n
        grid_pos, block_pos, end_pos = struct.unpack_from("<qqq", data, o)
        out[names[0]] = (block_pos, end_pos)
        o = end_pos
    return out


def corrupt(name, grid, back, message_end):
    """A copy of the bake with one bit flipped `back` bytes before the end of grid's block, the
    first of those offsets that `vdb_bake inspect` refuses with a line ending in message_end."""
    data = read_bytes(settings.output)
    block, end = grid_blocks(data)[grid]
    path = os.path.join(work, name)
    for k in back:
        b = bytearray(data)
        b[end - k] ^= 0x10
        with open(path, "wb") as f:
            f.write(b)
        line = cli_refusal(path, accepted_ok=True)  # a flipped display-grid value passes
        if line and line.endswith(message_end):
            return path, line
    check(False, f"no flip in the last bytes of grid {grid} gives '{message_end}': {line}")


prefs.use_module = False  # vdb_bake's check through the executable: `vdb_bake inspect`
truncated = os.path.join(work, "truncated.vdb")
with open(truncated, "wb") as f:
    f.write(read_bytes(settings.output)[:-10])
message = cli_refusal(truncated)
check(message.startswith(f"vdb_bake: error: {truncated}: not a readable VDB file (truncated: ")
      and message.endswith(f"the file has {os.path.getsize(truncated)} bytes)"), message)
import_refused(truncated, message)
flipped, message = corrupt("flipped.vdb", "weight", range(4, 400, 4),
                           "does not match its checksum (the file is corrupt: a value or its place in the grid "
                           "changed after it was written)")
check(message == f"vdb_bake: error: {flipped}: grid 'weight' does not match its checksum (the file is corrupt: "
                 "a value or its place in the grid changed after it was written)", message)
import_refused(flipped, message)
undecodable, message = corrupt("undecodable.vdb", "emission", range(4, 400, 4),
                               "is corrupt (a compressed block does not decompress)")
check(message == f"vdb_bake: error: {undecodable}: grid 'emission' is corrupt (a compressed block does not "
                 "decompress)", message)
import_refused(undecodable, message)


def stdout_of(call):
    """What @call prints on the process's stdout: Blender prints an operator's reports there in
    background mode (the C library's stdout, so fd 1 is redirected)."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            result = call()
        finally:
            sys.stdout.flush()
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        return result, tmp.read().decode("utf-8", "replace")


# Without vdb_bake (no executable, no module) the import goes on and its report says so.
prefs.executable = os.path.join(work, "no_such_vdb_bake")
names = {o.name for o in scene.objects}
result, out = stdout_of(lambda: bpy.ops.vdb_bake.import_bake(filepath=settings.output))
check(result == {"FINISHED"}, result)
warning = [l for l in out.splitlines() if l.startswith("Warning: ")]
added = [o for o in scene.objects if o.name not in names]
check(len(added) == 1 and added[0].type == "VOLUME", [o.name for o in added])
unchecked = added[0]
check(warning == [f"Warning: imported {unchecked.name} (radiance grid emission) without vdb_bake's check of "
                  f"{settings.output}: vdb_bake executable not found: set it in the add-on's preferences "
                  f"({prefs.executable} is not an executable file)"], out)
bpy.data.objects.remove(unchecked)
prefs.executable = vdb_bake
prefs.use_module = True

# --- Cycles frame of the imported bake vs vdb_bake render --mode direct --------------------------
W = H = 64
for o in room:
    o.hide_render = True
baked.hide_render = True
baked_world = scene.world  # the world the bakes above read (put back for the module's bake)
world = bpy.data.worlds.new("black")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.cycles.use_adaptive_sampling = False
scene.cycles.use_denoising = False
scene.cycles.max_bounces = 0
scene.cycles.volume_step_rate = 0.5
scene.cycles.volume_max_steps = 4096
scene.cycles.seed = 1
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = W, H, 100
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.view_settings.view_transform = "Standard"
blender_exr = os.path.join(work, "blender.exr")
scene.render.filepath = blender_exr
bpy.ops.render.render(write_still=True)

# The same camera in vdb_bake's scene space (glTF: Blender (x, y, z) -> (x, z, -y)).
def to_gltf(v):
    return f"{v[0]:.9g},{v[2]:.9g},{-v[1]:.9g}"


eye = cam.location
target = cam.matrix_world @ Vector((0.0, 0.0, -1.0))
direct_exr = os.path.join(work, "direct.exr")
subprocess.run([vdb_bake, "render", glb, "--cache", settings.output, "--mode", "direct",
                "--eye", to_gltf(eye), "--target", to_gltf(target), "--up", "0,1,0", "--fov", "60",
                "--width", str(W), "--height", str(H), "--spp", "16", "-o", direct_exr, "--quiet"],
               check=True)


def load(path):
    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], dtype=np.float64).reshape(img.size[1], img.size[0], 4)[::-1]
    return 0.2126 * px[..., 0] + 0.7152 * px[..., 1] + 0.0722 * px[..., 2]  # row 0 = top


a, b = load(blender_exr), load(direct_exr)
check(a.shape == b.shape == (H, W), (a.shape, b.shape))
ma, mb = a.mean(), b.mean()
print(f"mean luminance: Blender {ma:.5g}, vdb_bake direct {mb:.5g} W/(sr m^2), ratio {ma / mb:.4f}")
check(mb > 0 and abs(ma / mb - 1.0) <= 0.05, f"mean luminance differs by {100 * (ma / mb - 1):.1f} %")
worst = 0.0
rows = []
for r in range(4):
    row = []
    for c in range(4):
        ra = a[r * 16:(r + 1) * 16, c * 16:(c + 1) * 16].mean()
        rb = b[r * 16:(r + 1) * 16, c * 16:(c + 1) * 16].mean()
        d = ra / rb - 1.0
        row.append(d)
        worst = max(worst, abs(d))
    rows.append(row)
    print("regions (Blender/direct - 1, %):", " ".join(f"{100 * d:+6.1f}" for d in row))
check(worst <= 0.10, f"a region of the 4 x 4 grid differs by {100 * worst:.1f} % (> 10 %)")
face_on = a[16:48, 16:48].mean() / b[16:48, 16:48].mean() - 1.0
print(f"back wall face-on (central 32 x 32): {100 * face_on:+.2f} %")
check(abs(face_on) <= 0.03, f"the face-on back wall differs by {100 * face_on:.2f} % (> 3 %)")
print(f"blender add-on: installed from its zip, baked and imported, imported again (import only); "
      f"Cycles vs vdb_bake direct: mean {100 * (ma / mb - 1):+.1f} %, worst of 4 x 4 regions "
      f"{100 * worst:.1f} %, face-on {100 * face_on:+.2f} %")

# --- operator 1 again, through the vdb_bake Python module (issue #20) ---------------------------
# With the module's folder in the preferences the add-on bakes in Blender's own process (no
# executable needed) and writes the same bake: every lookup of the two files agrees bit for bit.
module_dir = os.path.abspath(sys.argv[3]) if len(sys.argv) > 3 else None
if module_dir and importlib.machinery.PathFinder.find_spec("vdb_bake", [module_dir]) is None:
    # The module is built for one CPython (the build's, 3.11): Blender 5.1 and later run 3.13.
    # The add-on refuses that folder naming Blender's Python, and bakes with the executable
    # when the folder is cleared (the first bake above).
    built = sorted(f for f in os.listdir(module_dir) if f.startswith("vdb_bake.") and f.endswith(".so"))
    check(built, f"{module_dir} has no vdb_bake module at all")
    prefs.module_dir = module_dir
    refused(f"Python module folder: {module_dir} has no vdb_bake module for Blender's Python "
            f"{sys.version_info[0]}.{sys.version_info[1]} (vdb_bake{importlib.machinery.EXTENSION_SUFFIXES[0]}; "
            "BUILD/python of a vdb_bake build)")
    prefs.module_dir = ""
    check("vdb_bake" not in sys.modules, "a module of another Python was imported")
    print(f"blender add-on: the module path is not run on Blender {bpy.app.version_string}: {module_dir} "
          f"holds {', '.join(built)}, not one for Python {sys.version_info[0]}.{sys.version_info[1]}; "
          "the add-on refuses that folder and bakes with the executable")
elif module_dir:
    prefs.module_dir = module_dir
    prefs.executable = os.path.join(work, "no_such_vdb_bake")  # the module path must not need it
    cli_output = settings.output
    settings.output = os.path.join(work, "bake_module.vdb")
    # The scene as the CLI bake saw it: the room rendered again, its world back.
    for o in room:
        o.hide_render = False
    scene.world = baked_world
    result = bpy.ops.vdb_bake.bake("INVOKE_DEFAULT")
    check(result == {"FINISHED"}, result)
    import vdb_bake as module  # noqa: E402  (the add-on imported it from module_dir)
    check(os.path.dirname(os.path.abspath(module.__file__)) == module_dir, module.__file__)
    check(settings.progress == 1.0 and settings.status.startswith("baked "), (settings.progress, settings.status))
    meta_m = read_file_metadata(settings.output)
    for key in ("scene_hash", "photons", "seed", "resolution", "voxel_size", "radius", "emission_grid"):
        check(meta_m[key] == meta[key], (key, meta_m[key], meta[key]))
    check(meta_m["command_line"].startswith("python"), meta_m["command_line"])
    scene_m = module.Scene.load(os.path.join(work, "bake_module_scene.json"))
    a_cache = module.Cache.load(cli_output, scene_m)
    b_cache = module.Cache.load(settings.output, scene_m)
    rng = np.random.default_rng(2)
    lo, hi = (np.asarray(b) for b in scene_m.bounds)
    pts = (lo + rng.random((100000, 3)) * (hi - lo)).astype(np.float32)
    nrm = rng.normal(size=(100000, 3))
    nrm = (nrm / np.linalg.norm(nrm, axis=1, keepdims=True)).astype(np.float32)
    ea, eb = a_cache.query(pts, nrm), b_cache.query(pts, nrm)
    check(np.array_equal(ea, eb), "the module's bake differs from the CLI's")
    check(np.count_nonzero(ea.any(axis=1)) > 1000, "the compared lookups are all black")
    # Cancelling (Esc) stops the module's bake without a file: ModuleBake.cancel.
    from vdb_bake_addon.bake_process import ModuleBake  # noqa: E402
    stopped = os.path.join(work, "bake_cancelled.vdb")
    mb = ModuleBake(module, os.path.join(work, "bake_module_scene.json"), stopped, 48, 10**9)
    while mb.poll() and mb.fraction <= 0.08:  # until photons are being traced
        time.sleep(0.05)
    mb.cancel()
    check(mb.returncode == 130 and not os.path.exists(stopped), (mb.returncode, mb.error))
    # The import's check through the module (no executable here): Cache.load's line as the CLI
    # prints it; a grid Cache.load does not read (the display grids) is read by Blender at import.
    import_refused(truncated, cli_refusal(truncated))
    import_refused(flipped, cli_refusal(flipped))
    import_refused(undecodable, f"{undecodable}: Blender cannot read grid 'emission' (the file is corrupt)")
    # Another module folder once one is loaded (sweep 18: the first module was used silently).
    other = os.path.join(work, "other_module")
    os.makedirs(other)
    with open(os.path.join(other, "vdb_bake.py"), "w") as f:
        f.write("raise ImportError('not to be imported')\n")
    loaded_from = os.path.realpath(module_dir)
    prefs.module_dir = other
    refused(f"Python module folder: the vdb_bake module of {loaded_from} is loaded; restart Blender to use "
            f"the one in {other}")
    prefs.module_dir = ""
    refused(f"Python module folder: cleared, but the vdb_bake module of {loaded_from} is loaded; restart "
            "Blender to use Blender's module path")
    prefs.module_dir = module_dir
    check(sys.modules["vdb_bake"] is module, "the module was replaced")
    print(f"blender add-on through the python module {module.__file__}: the same bake as the CLI's "
          f"({np.count_nonzero(ea.any(axis=1))} lit lookups equal), cancel leaves no file")
