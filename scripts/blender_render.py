"""Renders a vdb_bake bake in Blender (Cycles, CPU) as a volume whose colour is the baked
outgoing radiance, seen from a camera of the scene file. Used by scripts/docs-images.sh for
docs/images/cornell_blender.png; docs/USER_GUIDE.md explains the shader set-up, which is the
recipe to copy into your own Blender scenes.

Run it with the Python of the bpy venv (scripts/install-bpy.sh):
    ~/.cache/vdb_bake/bpy-venv/bin/python scripts/blender_render.py BAKE.vdb SCENE.json OUT.png \
        [--camera NAME | --eye X,Y,Z --target X,Y,Z [--up X,Y,Z] [--fov DEG]]
        [--width 384] [--height 384] [--samples 16] [--blend OUT.blend]
Cameras are given as for `vdb_bake render` (scene units, Y-up, fov along the shorter image side).

The shader (a Principled Volume on the volume object):
  * Density Attribute `density` (the bake's shell: density_value = 3/voxel_size on surface
    voxels), Density = k, Color and Absorption Color black: a pure absorber, so the shell hides
    what is behind it, with optical depth 3k across one voxel.
  * Emission Color = Attribute `emission` (`color`/`Cd` in files before cache_format 2),
    Emission Strength = k*density_value.
    Emission proportional to absorption makes the radiance leaving the shell
        L = (emission / extinction) * (1 - exp(-tau)) = color * (1 - exp(-tau)),
    i.e. the baked radiance (1 - exp(-3k) = 99.75 % of it for k = 2), face-on and grazing alike.
    tools/blender/vdb_bake_addon (the Blender add-on) builds the same material.
    A constant strength (not the density attribute) is used because Cycles interpolates both
    grids trilinearly; color*density_value then tracks density exactly across the shell.
  * The volume's Render > Space stays Object (Blender's default): density and emission are then
    per object-space unit, i.e. per scene unit like the density grid, whatever the object's scale
    (the object is scaled by meters_per_unit to put the scene in metres). With Space World they
    would be per metre and would need dividing by meters_per_unit.
  * The object is rotated +90 degrees about X (the scene is Y-up, Blender is Z-up), as Blender's
    glTF importer does, and moved by half a voxel along each scene axis, -voxel_size/2: Cycles
    draws each voxel's value half a voxel off the position OpenVDB (and the bake) gives it.
--shader emit-only instead renders the shell as emission without absorption (Density 0, Emission
Strength 1/voxel_size): the radiance then grows with the path length through the shell (grazing
walls brighten, overlapping shells add) and nothing occludes anything; docs/USER_GUIDE.md shows
it next to the recipe as what not to do.
No lights, black world: everything in the picture is the bake. View transform Standard, so the
PNG is sRGB of the linear radiance, like vdb_bake render's PNGs.
"""
import argparse
import json
import math
import os
import sys

import bpy
from mathutils import Matrix, Vector


def fail(msg):
    print(f"blender_render: error: {msg}", file=sys.stderr)
    sys.exit(1)


ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("vdb", help="a vdb_bake bake (.vdb)")
ap.add_argument("scene", help="the scene file it was baked from (.json): camera and units")
ap.add_argument("output", help="output image (.png)")
ap.add_argument("--camera", help="camera name in the scene file (default: its first)")
ap.add_argument("--eye", help="camera position x,y,z, scene units (instead of --camera)")
ap.add_argument("--target", help="point looked at, x,y,z, scene units (with --eye)")
ap.add_argument("--up", default="0,1,0", help="up vector (with --eye; default 0,1,0)")
ap.add_argument("--fov", type=float, default=45.0, help="degrees (with --eye; default 45)")
ap.add_argument("--width", type=int, default=384)
ap.add_argument("--height", type=int, default=384)
ap.add_argument("--samples", type=int, default=16, help="Cycles samples per pixel")
ap.add_argument("--density-scale", type=float, default=2.0,
                help="k: shell optical depth per voxel is 3k (default 2: 99.75%% opaque)")
ap.add_argument("--shader", choices=("recipe", "emit-only"), default="recipe",
                help="recipe (default): absorbing shell emitting colour; emit-only: see above")
ap.add_argument("--step-rate", type=float, default=0.5,
                help="Cycles volume step rate (steps per voxel = 1/rate)")
ap.add_argument("--threads", type=int, default=0, help="render threads (0 = all cores)")
ap.add_argument("--blend", help="also save the set-up as a .blend file")
args = ap.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])

for path in (args.vdb, args.scene):
    if not os.path.isfile(path):
        fail(f"{path}: no such file")
try:
    scene_json = json.load(open(args.scene))
except (OSError, ValueError) as e:
    fail(f"{args.scene}: {e}")
meters_per_unit = float(scene_json.get("meters_per_unit", 1.0))


def vec3(flag, text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3:
        fail(f"{flag}: expected x,y,z, got '{text}'")
    return v


if args.eye or args.target:
    if not (args.eye and args.target) or args.camera:
        fail("--eye and --target go together, and exclude --camera")
    cam_json = {"eye": vec3("--eye", args.eye), "target": vec3("--target", args.target),
                "up": vec3("--up", args.up), "fov": args.fov}
else:
    cameras = scene_json.get("cameras", [])
    if not cameras:
        fail(f"{args.scene}: no cameras; give --eye and --target")
    if args.camera:
        cameras = [c for c in cameras if c.get("name") == args.camera]
        if not cameras:
            fail(f"{args.scene}: no camera named '{args.camera}'")
    cam_json = cameras[0]

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene

# --- the bake as a volume object ---------------------------------------------------------------
if bpy.ops.object.volume_import(filepath=os.path.abspath(args.vdb), files=[]) != {"FINISHED"}:
    fail(f"{args.vdb}: Blender could not import it")
obj = bpy.context.active_object
volume = obj.data
if not volume.grids.load():
    fail(f"{args.vdb}: {volume.grids.error_message}")
grids = {g.name: g for g in volume.grids}
# The radiance: `emission` (cache_format 2); files before it held it in `color` or `Cd`, next to
# an `albedo` grid (docs/CACHE_FORMAT.md).
color_name = ("emission" if "emission" in grids else
              "color" if "color" in grids and "albedo" in grids else
              "Cd" if "Cd" in grids and "albedo" in grids else None)
if "density" not in grids or color_name is None:
    fail(f"{args.vdb}: not a vdb_bake bake (needs grids density and emission; has "
         f"{', '.join(sorted(grids))})")
# Voxel size from the grid transform (index -> object space is a uniform scale by it). The shell
# density is 3/voxel_size by construction (docs/CACHE_FORMAT.md, `density_value`).
voxel_size = grids["density"].matrix_object[0][0]
density_value = 3.0 / voxel_size

# Scene (Y-up, scene units) -> Blender (Z-up, metres): rotate +90 degrees about X, scale by
# meters_per_unit; a scene point (x, y, z) lands at meters_per_unit * (x, -z, y).
to_blender = Matrix.Rotation(math.radians(90.0), 4, "X") @ Matrix.Scale(meters_per_unit, 4)
obj.rotation_euler = (math.radians(90.0), 0.0, 0.0)
obj.scale = (meters_per_unit,) * 3
# Cycles (Blender 4.5) draws voxel (i, j, k)'s value at index position (i, j, k) + 0.5, half a
# voxel off OpenVDB's convention (value at the voxel centre, index (i, j, k)) that the bake's
# transform follows: measured with a one-voxel grid, and on the Cornell box, where the shift
# registers Blender's picture with vdb_bake's. Move the object back by half a voxel per axis.
obj.location = to_blender @ Vector((-0.5 * voxel_size,) * 3)
# Object space: density and emission per scene unit, like the grid (not per metre of the world).
volume.render.space = "OBJECT"
k = args.density_scale

mat = bpy.data.materials.new("vdb_bake radiance")
mat.use_nodes = True
nodes, links = mat.node_tree.nodes, mat.node_tree.links
nodes.clear()
out = nodes.new("ShaderNodeOutputMaterial")
pv = nodes.new("ShaderNodeVolumePrincipled")
attr = nodes.new("ShaderNodeAttribute")
attr.attribute_name = color_name
attr.location = (-300, 0)
out.location = (300, 0)
pv.inputs["Density Attribute"].default_value = "density"
pv.inputs["Density"].default_value = k if args.shader == "recipe" else 0.0
pv.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
pv.inputs["Absorption Color"].default_value = (0.0, 0.0, 0.0, 1.0)
pv.inputs["Emission Strength"].default_value = (k * density_value if args.shader == "recipe"
                                               else 1.0 / voxel_size)
links.new(attr.outputs["Color"], pv.inputs["Emission Color"])
links.new(pv.outputs["Volume"], out.inputs["Volume"])
mat.cycles.volume_interpolation = "LINEAR"
volume.materials.append(mat)



# --- camera: the scene file's, through the same Y-up -> Z-up rotation --------------------------
def point(p):
    return to_blender @ Vector(p)


eye = point(cam_json["eye"])
target = point(cam_json["target"])
up = (to_blender.to_3x3() @ Vector(cam_json.get("up", [0.0, 1.0, 0.0]))).normalized()
forward = (target - eye).normalized()
right = forward.cross(up).normalized()
true_up = right.cross(forward)
# Blender cameras look along local -Z with local +Y up.
rot = Matrix((right, true_up, -forward)).transposed()
cam_data = bpy.data.cameras.new("camera")
cam = bpy.data.objects.new("camera", cam_data)
scene.collection.objects.link(cam)
cam.matrix_world = Matrix.Translation(eye) @ rot.to_4x4()
fov = math.radians(float(cam_json.get("fov", 45.0)))  # vdb_bake: along the shorter image axis
if args.width >= args.height:
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = fov
else:
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.angle_x = fov
cam_data.clip_start = 0.01
cam_data.clip_end = 1000.0
scene.camera = cam

# --- render settings -------------------------------------------------------------------------
world = bpy.data.worlds.new("black")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = args.samples
scene.cycles.use_adaptive_sampling = False
scene.cycles.use_denoising = False
scene.cycles.volume_step_rate = args.step_rate
scene.cycles.volume_max_steps = 4096
scene.cycles.max_bounces = 0  # nothing scatters: emission and absorption only
scene.cycles.seed = 1
if args.threads > 0:
    scene.render.threads_mode = "FIXED"
    scene.render.threads = args.threads
scene.render.resolution_x = args.width
scene.render.resolution_y = args.height
scene.render.resolution_percentage = 100
scene.render.film_transparent = False
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0.0
scene.view_settings.gamma = 1.0
scene.render.image_settings.file_format = "PNG"
scene.render.image_settings.color_mode = "RGB"
scene.render.image_settings.color_depth = "8"
scene.render.filepath = os.path.abspath(args.output)

if args.blend:
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(args.blend))
bpy.ops.render.render(write_still=True)
print(f"blender_render: {args.output} ({args.shader}, {args.width}x{args.height}, "
      f"{args.samples} spp, Blender "
      f"{bpy.app.version_string}; voxel {voxel_size:.4g} scene units, density {density_value:.4g}"
      f"/unit, {meters_per_unit:g} m/unit, radiance grid {color_name})")
