#!/usr/bin/env python3
"""Issue #30's interior: the materials issue's room (bench/cycles_interior/build_room.py:
Principled walls, a glossy floor, a rough gold sphere, an emissive panel, a point light and a
soft-edged spot) with what glTF cannot carry: a window in the right wall, a rectangular area
light, a sun of finite angle shining through the window, a sky colour, and light radii. Built in
bpy (Blender 4.5), written as a vdb_bake scene file by the add-on's scene writer
(tools/blender/vdb_bake_addon/scene_writer.py, read from Blender itself) and rendered by Cycles.

Run with the bpy wheel's Python (scripts/install-bpy.sh):
    ~/.cache/vdb_bake/bpy-venv/bin/python tests/integration/cycles_blender_interior.py --out DIR
        [--samples N] [--width W] [--height H] [--seed S] [--threads T] [--skip-render]
        [--addon VDB_BAKE]

Writes to DIR: room_scene.json and room_scene/ (the scene writer's), room.blend, warnings.txt
(the writer's warnings, one a line), cycles_<N>.exr and cycles_<N>.json (as build_room.py).
With --addon the add-on is installed from its zip (BLENDER_USER_SCRIPTS must name a scratch
folder) and, after the Cycles render, its bake operator bakes the scene at the panel's defaults
with the executable VDB_BAKE into DIR/room.vdb, writing DIR/room_scene.json itself (the same
writer) and its warnings into warnings.txt.
"""
import argparse
import importlib.util
import json
import math
import os
import subprocess
import sys
import time

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "bench", "cycles_interior"))
import build_room  # noqa: E402 (the materials issue's room, one definition)
from build_room import RX, RY, RZ, aim, plane, setup_cycles  # noqa: E402

# The add-on's scene writer, loaded from its file (the add-on package needs Blender's add-on
# machinery; the writer needs only bpy).
_spec = importlib.util.spec_from_file_location(
    "scene_writer", os.path.join(REPO, "tools", "blender", "vdb_bake_addon", "scene_writer.py"))
scene_writer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene_writer)

# The window in the right wall (x = RX): y in [-WY, WY], z in [WZ0, WZ1].
WY, WZ0, WZ1 = 0.6, 0.9, 2.1


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-render", action="store_true")
    ap.add_argument("--addon", metavar="VDB_BAKE", help="bake with the add-on's operator")
    return ap.parse_args(argv)


def install_addon(out):
    zip_path = os.path.join(out, "vdb_bake_addon.zip")
    subprocess.run([sys.executable, os.path.join(REPO, "tools", "blender", "make_addon_zip.py"),
                    zip_path], check=True)
    if bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True) != {"FINISHED"} or \
            bpy.ops.preferences.addon_enable(module="vdb_bake_addon") != {"FINISHED"}:
        sys.exit("cycles_blender_interior: the add-on did not install")


def addon_bake(out, exe):
    """The add-on's bake at the panel's defaults (resolution, photons, seed); its warnings."""
    prefs = bpy.context.preferences.addons["vdb_bake_addon"].preferences
    prefs.executable = exe
    prefs.use_module = False
    settings = bpy.context.scene.vdb_bake
    settings.output = os.path.join(out, "room.vdb")
    import vdb_bake_addon  # noqa: E402 (installed by install_addon)
    warnings = []
    report = vdb_bake_addon._report_warnings

    def keep(op, job):
        warnings.extend(job.warnings)
        report(op, job)
    vdb_bake_addon._report_warnings = keep
    if bpy.ops.vdb_bake.bake() != {"FINISHED"}:
        sys.exit(f"cycles_blender_interior: the add-on's bake failed: {settings.status}")
    vdb_bake_addon._report_warnings = report
    return warnings


def build():
    sc = build_room.build()
    # The right wall with a window: four quads around the opening, facing into the room (-X).
    wall = bpy.data.objects["WallRight"]
    mat = wall.data.materials[0]
    bpy.data.objects.remove(wall)
    h = math.pi / 2
    # A plane turned (0, -90 deg, 0): its local X runs along world +Z, its Y along world +Y.
    plane("WallRightBelow", (WZ0, 2 * RY), (RX, 0, WZ0 / 2), (0, -h, 0), mat)
    plane("WallRightAbove", (RZ - WZ1, 2 * RY), (RX, 0, (WZ1 + RZ) / 2), (0, -h, 0), mat)
    plane("WallRightLeft", (WZ1 - WZ0, RY - WY), (RX, -(RY + WY) / 2, (WZ0 + WZ1) / 2), (0, -h, 0), mat)
    plane("WallRightRight", (WZ1 - WZ0, RY - WY), (RX, (RY + WY) / 2, (WZ0 + WZ1) / 2), (0, -h, 0), mat)

    # The point light and the spot get Blender's default soft radius (soft falloff on).
    bpy.data.lights["PointLight"].shadow_soft_size = 0.1
    bpy.data.lights["SpotLight"].shadow_soft_size = 0.05

    # A rectangular area light under the ceiling over the back-left, 1.0 x 0.4 m, 80 W.
    al = bpy.data.lights.new("AreaLight", type="AREA")
    al.shape = "RECTANGLE"
    al.size, al.size_y = 1.0, 0.4
    al.energy = 80.0
    al.color = (1.0, 0.93, 0.85)
    alo = bpy.data.objects.new("AreaLight", al)
    alo.location = (-1.0, 0.7, RZ - 0.05)
    alo.rotation_euler = (0.0, 0.0, math.radians(20.0))  # faces down (-Z), turned about Z
    sc.collection.objects.link(alo)

    # A sun of 4 degrees through the window onto the floor: it travels -X and down.
    sun = bpy.data.lights.new("Sun", type="SUN")
    sun.energy = 3.0
    sun.angle = math.radians(4.0)
    sun.color = (1.0, 0.95, 0.88)
    suno = bpy.data.objects.new("Sun", sun)
    suno.location = (4.0, 0.3, 4.0)
    sc.collection.objects.link(suno)
    aim(suno, (0.0, 0.0, 0.0))

    # A sky colour: the world's Background, constant.
    bg = sc.world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (0.45, 0.6, 0.9, 1.0)
    bg.inputs["Strength"].default_value = 1.0
    return sc


def main():
    args = parse_args()
    args.time_limit = 0.0  # setup_cycles: a fixed sample count
    os.makedirs(args.out, exist_ok=True)
    sc = build()  # first: it resets Blender to its factory settings
    if args.addon:
        install_addon(os.path.abspath(args.out))
    setup_cycles(sc, args)
    if not args.addon:  # else the add-on writes it, when it bakes
        scene_file = os.path.join(os.path.abspath(args.out), "room_scene.json")
        warnings = scene_writer.write_scene(bpy.context, scene_file)
        with open(os.path.join(args.out, "warnings.txt"), "w") as f:
            f.writelines(w + "\n" for w in warnings)
        print("wrote", scene_file, f"({len(warnings)} warnings)")
        for w in warnings:
            print("warning:", w)
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(os.path.abspath(args.out), "room.blend"))
    if args.skip_render:
        return
    stem = f"cycles_{args.samples}"
    exr = os.path.join(os.path.abspath(args.out), stem + ".exr")
    sc.render.filepath = exr
    t0 = time.time()
    bpy.ops.render.render(write_still=True)
    wall = time.time() - t0
    with open(os.path.join(args.out, stem + ".json"), "w") as f:
        json.dump({"exr": os.path.basename(exr), "wall_seconds": wall, "samples": args.samples,
                   "seed": args.seed, "width": args.width, "height": args.height,
                   "blender": bpy.app.version_string}, f, indent=2)
    print(f"wrote {exr} in {wall:.1f} s")
    if args.addon:
        warnings = addon_bake(os.path.abspath(args.out), os.path.abspath(args.addon))
        with open(os.path.join(args.out, "warnings.txt"), "w") as f:
            f.writelines(w + "\n" for w in warnings)
        print("wrote", os.path.join(args.out, "room.vdb"), f"by the add-on ({len(warnings)} warnings)")


if __name__ == "__main__":
    main()
