#!/usr/bin/env python3
"""Build the issue #29 interior in Blender (bpy 4.5), export it as glTF, render it with Cycles.

Run with the bpy wheel's Python:
    ~/.cache/vdb_bake/bpy-venv/bin/python bench/cycles_interior/build_room.py --out DIR

Writes to DIR:
    room.glb                 Blender's own glTF exporter (GLB, Y-up, lights + cameras, default
                             lighting mode 'SPEC' = "Standard")
    room.blend               the scene as built
    cycles_<N>.exr           linear float EXR, scene-referred radiance (Cycles, CPU, N samples)
    cycles_<N>.json          wall time of the render and the settings used
With --time-limit T the render stops after T seconds (Cycles' time_limit) and is written as
cycles_t<T>s.exr / .json; --tag overrides the file stem.
"""
import argparse
import json
import math
import os
import sys
import time

import bpy

CAMERA_NAME = "RoomCamera"

# Room: x in [-2, 2], y in [-1.5, 1.5], z in [0, 2.7] (Blender Z-up, metres).
RX, RY, RZ = 2.0, 1.5, 2.7


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "out"))
    ap.add_argument("--samples", type=int, default=2048)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=192)
    ap.add_argument("--time-limit", type=float, default=0.0,
                    help="Cycles scene.cycles.time_limit in seconds (0 = none); samples then default to a large cap")
    ap.add_argument("--threads", type=int, default=0, help="Cycles render threads (0 = all cores)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tag", default=None, help="output stem (default cycles_<samples> or cycles_t<limit>s)")
    ap.add_argument("--skip-render", action="store_true", help="only build, export and save")
    ap.add_argument("--skip-export", action="store_true", help="do not rewrite room.glb / room.blend")
    return ap.parse_args(argv)


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def principled(name, base, roughness=None, metallic=None):
    """A Principled BSDF at Blender's defaults except what is given."""
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*base, 1.0)
    if roughness is not None:
        p.inputs["Roughness"].default_value = roughness
    if metallic is not None:
        p.inputs["Metallic"].default_value = metallic
    return m


def emission(name, color, strength):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (*color, 1.0)
    em.inputs["Strength"].default_value = strength
    nt.links.new(em.outputs["Emission"], out.inputs["Surface"])
    return m


def plane(name, size, location, rotation, material):
    """Blender's plane primitive (one quad, normal +Z before rotation), single-sided."""
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=location, rotation=rotation)
    ob = bpy.context.active_object
    ob.name = name
    ob.scale = (size[0], size[1], 1.0)
    ob.data.materials.append(material)
    return ob


def build():
    reset()
    sc = bpy.context.scene

    wall = principled("Wall", (0.80, 0.76, 0.68))          # warm off-white paint
    accent = principled("AccentWall", (0.55, 0.22, 0.16))  # terracotta back wall
    ceiling = principled("Ceiling", (0.85, 0.85, 0.85))
    floor = principled("WoodFloor", (0.40, 0.22, 0.10), roughness=0.3)
    gold = principled("RoughGold", (1.0, 0.766, 0.336), roughness=0.4, metallic=1.0)
    panel = emission("LightPanel", (1.0, 0.95, 0.85), 10.0)

    # Six single-sided quads, each facing into the room (as an artist would add planes and rotate them).
    h = math.pi / 2
    plane("Floor", (2 * RX, 2 * RY), (0, 0, 0), (0, 0, 0), floor)                      # normal +Z
    plane("Ceiling", (2 * RX, 2 * RY), (0, 0, RZ), (math.pi, 0, 0), ceiling)          # normal -Z
    plane("WallBack", (2 * RX, RZ), (0, RY, RZ / 2), (h, 0, 0), accent)                # normal -Y
    plane("WallFront", (2 * RX, RZ), (0, -RY, RZ / 2), (-h, 0, 0), wall)               # normal +Y
    plane("WallLeft", (RZ, 2 * RY), (-RX, 0, RZ / 2), (0, h, 0), wall)                 # normal +X
    plane("WallRight", (RZ, 2 * RY), (RX, 0, RZ / 2), (0, -h, 0), wall)                # normal -X

    # Ceiling light panel 0.6 x 0.6 m, 5 mm below the ceiling, facing down. (Cycles' emission
    # shader emits from both faces; the back face lights only the ceiling patch it covers.)
    plane("LightPanel", (0.6, 0.6), (0.3, 0.6, RZ - 0.005), (math.pi, 0, 0), panel)

    # Rough gold sphere resting on the floor.
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=0.45, location=(0.6, 0.4, 0.45))
    sph = bpy.context.active_object
    sph.name = "GoldSphere"
    bpy.ops.object.shade_smooth()
    sph.data.materials.append(gold)

    # Point light (power in W, radius 0: a true point, as glTF carries).
    pl = bpy.data.lights.new("PointLight", type="POINT")
    pl.energy = 40.0
    pl.color = (1.0, 0.9, 0.75)
    pl.shadow_soft_size = 0.0
    plo = bpy.data.objects.new("PointLight", pl)
    plo.location = (0.9, -0.5, 2.2)
    sc.collection.objects.link(plo)

    # Spot light with a soft edge aimed at the sphere (radius 0).
    sl = bpy.data.lights.new("SpotLight", type="SPOT")
    sl.energy = 100.0
    sl.color = (0.85, 0.9, 1.0)
    sl.spot_size = math.radians(50.0)
    sl.spot_blend = 0.3
    sl.shadow_soft_size = 0.0
    slo = bpy.data.objects.new("SpotLight", sl)
    slo.location = (-1.6, -1.1, 2.5)
    sc.collection.objects.link(slo)
    aim(slo, (0.6, 0.4, 0.3))

    # Camera inside the room, near the front-left corner, looking towards the back-right.
    add_camera(sc, CAMERA_NAME, (-1.75, -1.3, 1.55), (0.9, 1.0, 1.25))
    black_world(sc)
    return sc


def add_camera(sc, name, location, target, lens=20.0):
    """The scene's camera: @p lens mm on Blender's 36 mm sensor, fit AUTO (20 mm: about 84 deg
    across the larger image side), at @p location looking at @p target."""
    cd = bpy.data.cameras.new(name)
    cd.lens = lens
    cd.sensor_fit = "AUTO"
    co = bpy.data.objects.new(name, cd)
    co.location = location
    sc.collection.objects.link(co)
    aim(co, target)
    sc.camera = co
    return co


def black_world(sc):
    """World: black, no ambient."""
    world = bpy.data.worlds.new("Black")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    sc.world = world


def aim(ob, target):
    from mathutils import Vector
    d = Vector(target) - ob.location
    ob.rotation_euler = d.to_track_quat("-Z", "Y").to_euler()


def setup_cycles(sc, args):
    sc.render.engine = "CYCLES"
    c = sc.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0              # "Filter Glossy" off: no roughness blur (bias)
    c.light_sampling_threshold = 0.0  # no light culling
    c.max_bounces = 64
    c.diffuse_bounces = 64
    c.glossy_bounces = 64
    c.transmission_bounces = 64
    c.volume_bounces = 64
    c.transparent_max_bounces = 64
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.seed = args.seed
    if args.time_limit > 0:
        c.time_limit = args.time_limit
        c.samples = 65536  # the time limit stops it first
    else:
        c.time_limit = 0.0
        c.samples = args.samples
    r = sc.render
    r.resolution_x = args.width
    r.resolution_y = args.height
    r.resolution_percentage = 100
    r.film_transparent = False
    r.use_compositing = False
    r.use_sequencer = False
    r.threads_mode = "FIXED" if args.threads > 0 else "AUTO"
    if args.threads > 0:
        r.threads = args.threads
    vs = sc.view_settings
    vs.view_transform = "Standard"
    vs.look = "None"
    vs.exposure = 0.0
    vs.gamma = 1.0
    sc.display_settings.display_device = "sRGB"
    im = r.image_settings
    im.file_format = "OPEN_EXR"
    im.color_depth = "32"
    im.color_mode = "RGB"
    im.exr_codec = "ZIP"


def export(sc, out):
    glb = os.path.join(out, "room.glb")
    bpy.ops.export_scene.gltf(filepath=glb, export_format="GLB", export_lights=True,
                              export_cameras=True, export_yup=True,
                              export_import_convert_lighting_mode="SPEC")
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(out, "room.blend"))
    return glb


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    sc = build()
    setup_cycles(sc, args)
    if not args.skip_export:
        glb = export(sc, args.out)
        print("wrote", glb)
    if args.skip_render:
        return
    stem = args.tag or (f"cycles_t{args.time_limit:g}s" if args.time_limit > 0 else f"cycles_{args.samples}")
    exr = os.path.join(args.out, stem + ".exr")
    sc.render.filepath = exr
    last_stats = [""]

    def on_stats(stats):  # Cycles' status line, e.g. "... | Sample 37/65536"
        if "Sample " in stats and not stats.rstrip().endswith("Sample 0/" + str(sc.cycles.samples)):
            last_stats[0] = stats
    bpy.app.handlers.render_stats.append(on_stats)
    t0 = time.time()
    bpy.ops.render.render(write_still=True)
    wall = time.time() - t0
    bpy.app.handlers.render_stats.remove(on_stats)
    # Samples actually taken (a time-limited render stops early).
    import re
    m = re.findall(r"Sample (\d+)/(\d+)", last_stats[0])
    samples_done = int(m[-1][0]) if m else None
    meta = {
        "exr": os.path.basename(exr),
        "wall_seconds": wall,
        "samples_requested": sc.cycles.samples,
        "samples_done_last_status": samples_done,
        "last_status": last_stats[0],
        "time_limit": args.time_limit,
        "width": args.width, "height": args.height,
        "blender": bpy.app.version_string,
        "device": "CPU", "threads": sc.render.threads,
        "settings": {"adaptive_sampling": False, "denoising": False, "clamp": 0, "filter_glossy": 0,
                     "light_threshold": 0, "max_bounces": 64, "caustics": True,
                     "pixel_filter": "BOX 1.0", "view_transform": "Standard", "world": "black"},
    }
    with open(os.path.join(args.out, stem + ".json"), "w") as f:
        json.dump(meta, f, indent=2)
    print(f"wrote {exr} in {wall:.1f} s")


if __name__ == "__main__":
    main()
