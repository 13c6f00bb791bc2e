#!/usr/bin/env python3
"""Blender's area lights in Cycles and in vdb_bake: build a closed room in bpy (Blender 4.5) lit only
by three area lights (a rectangle, a disk, an ellipse), render it with Cycles, and write the same
scene as a vdb_bake JSON scene (docs/SCENE_FORMAT.md, `area_lights`).

Run with the bpy wheel's Python (scripts/install-bpy.sh):
    ~/.cache/vdb_bake/bpy-venv/bin/python tests/integration/cycles_area_lights.py --out DIR
        [--samples N] [--width W] [--height H] [--seed S] [--threads T] [--skip-render]

Writes to DIR:
    scene.json               the vdb_bake scene: one OBJ per material (world coordinates, metres,
                             Blender's Z up), each with a `material` override, the three
                             `area_lights` and the camera CAMERA_NAME
    <material>.obj           the evaluated mesh data of every object with that material, in world
                             coordinates, triangles wound counter-clockwise seen from the room
                             (Blender's own winding: every face's normal points into the room)
    area_lights.blend        the scene as built
    cycles_<N>.exr           linear float EXR, scene-referred radiance (Cycles, CPU, N samples)
    cycles_<N>.json          wall time of the render and the settings used

The scene (Blender Z up, metres): a room x in [-2, 2], y in [-1.5, 1.5], z in [0, 2.7] of six
inward-facing quads, Principled BSDF made Lambert (Specular IOR Level 0, roughness 1), and one
glossy metal box (metallic 1, roughness 0.25, white specular tint: Cycles' F82 tint then reduces
to Schlick's Fresnel, vdb_bake's) standing on the floor, so the lights' reflections matter. World
black (strength 0): the area lights are the only light.
  - "RectLight": RECTANGLE, size 0.8 x 0.5 with object scale (1.5, 0.8, 1): 1.2 x 0.4 m in the
    world, 60 W, white, under the ceiling, tilted and turned (its X is no world axis);
  - "DiskLight": DISK, size 0.25 with object scale 2: 0.5 m in the world, 40 W, orange;
  - "EllipseLight": ELLIPSE, 0.8 x 0.3 m (scale 1), 30 W, pale blue, 5 cm off the left wall,
    facing +X (sideways), turned 25 degrees about its normal.
Cycles applies an object's scale to an area light's size (the light's axes are the columns of
its object matrix, scale included; power stays the light's `energy`, so a scaled light of the
same energy is dimmer per m^2): the JSON gets size x |column| along each axis. A square or disk
scaled unequally along X and Y is a rectangle or an ellipse in Cycles, and is written so.

The camera (sensor fit AUTO, 4:3 landscape) converts as: eye = its location, target = eye +
its -Z (forward), up = its Y column; Blender's `angle` is along the sensor-fit axis (for AUTO the
larger image side, here the width), vdb_bake's `fov` along the shorter one:
fov = 2 atan(tan(angle / 2) * H / W).

Cycles settings as bench/cycles_interior/build_room.py's: CPU, fixed samples (no adaptive
sampling), no denoising, no clamping, Filter Glossy 0, light threshold 0, light tree (Blender's
default), 64 bounces of every kind (vdb_bake's path mode goes to 64, its photons to 100: fewer
Cycles bounces would bias the comparison in a closed room of albedo ~0.7), caustics on, box
pixel filter of width 1, Standard view transform, linear 32-bit EXR.
"""
import argparse
import json
import math
import os
import re
import sys
import time

import bpy  # first: it makes Blender's other modules (bmesh) importable
import bmesh
from mathutils import Matrix, Vector

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench",
                                "cycles_interior"))
# The interior benchmark's plane primitive, camera, black world and Cycles settings (one definition).
from build_room import add_camera, black_world, plane, setup_cycles  # noqa: E402

CAMERA_NAME = "AreaCamera"

# Room: x in [-2, 2], y in [-1.5, 1.5], z in [0, 2.7] (Blender Z-up, metres).
RX, RY, RZ = 2.0, 1.5, 2.7
ROOM_CENTRE = Vector((0.0, 0.0, RZ / 2))


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--samples", type=int, default=512)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--threads", type=int, default=0, help="Cycles render threads (0 = all cores)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tag", default=None, help="output stem (default cycles_<samples>)")
    ap.add_argument("--skip-render", action="store_true", help="only build and write the scenes")
    return ap.parse_args(argv)


def lambert(name, base):
    """A Principled BSDF made Lambert-like: Specular IOR Level 0 (no specular layer), roughness 1."""
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*base, 1.0)
    p.inputs["Specular IOR Level"].default_value = 0.0
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Metallic"].default_value = 0.0
    return m


def metal(name, base, roughness):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes["Principled BSDF"]
    p.inputs["Base Color"].default_value = (*base, 1.0)
    p.inputs["Metallic"].default_value = 1.0
    p.inputs["Roughness"].default_value = roughness
    return m



def open_box(name, dims, location, rot_z, material):
    """A box standing on the floor: Blender's cube without its bottom face (which would lie in the
    floor's plane), faces pointing out of the box (into the room)."""
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=location, rotation=(0, 0, rot_z))
    ob = bpy.context.active_object
    ob.name = name
    ob.scale = dims
    bm = bmesh.new()
    bm.from_mesh(ob.data)
    bm.normal_update()
    bmesh.ops.delete(bm, geom=[f for f in bm.faces if f.normal.z < -0.9], context="FACES_ONLY")
    bm.to_mesh(ob.data)
    bm.free()
    ob.data.materials.append(material)
    return ob


def area_light(sc, name, shape, size, size_y, energy, color, location, rotation, scale):
    ld = bpy.data.lights.new(name, type="AREA")
    ld.shape = shape
    ld.size = size
    if size_y is not None:
        ld.size_y = size_y
    ld.energy = energy
    ld.color = color
    ob = bpy.data.objects.new(name, ld)
    ob.location = location
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = rotation
    ob.scale = scale
    sc.collection.objects.link(ob)
    # vdb_bake supports only Blender's default spread (180 deg) and draws area lights invisible
    # to camera rays, Blender's default for lights; check both rather than assume them.
    if abs(ld.spread - math.pi) > 1e-6:
        sys.exit(f"{name}: spread {math.degrees(ld.spread)} deg is not Blender's default 180")
    if ob.visible_camera:
        sys.exit(f"{name}: visible to camera rays (Blender's default for lights is not)")
    if not ob.visible_glossy:
        sys.exit(f"{name}: not visible to glossy rays")
    return ob


def rot(axis_angles):
    """A rotation quaternion: the (axis, degrees) rotations applied in the order given."""
    q = Matrix.Identity(3)
    for axis, deg in axis_angles:
        q = Matrix.Rotation(math.radians(deg), 3, axis) @ q
    return q.to_quaternion()



def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene

    wall = lambert("Wall", (0.80, 0.78, 0.72))
    back = lambert("BackWall", (0.30, 0.50, 0.58))      # blue-green
    ceiling = lambert("Ceiling", (0.85, 0.85, 0.85))
    floor = lambert("Floor", (0.50, 0.40, 0.30))
    steel = metal("GlossyMetal", (0.90, 0.88, 0.85), 0.25)

    # Six quads, each facing into the room (checked when written).
    h = math.pi / 2
    plane("Floor", (2 * RX, 2 * RY), (0, 0, 0), (0, 0, 0), floor)                      # normal +Z
    plane("Ceiling", (2 * RX, 2 * RY), (0, 0, RZ), (math.pi, 0, 0), ceiling)          # normal -Z
    plane("WallBack", (2 * RX, RZ), (0, RY, RZ / 2), (h, 0, 0), back)                  # normal -Y
    plane("WallFront", (2 * RX, RZ), (0, -RY, RZ / 2), (-h, 0, 0), wall)               # normal +Y
    plane("WallLeft", (RZ, 2 * RY), (-RX, 0, RZ / 2), (0, h, 0), wall)                 # normal +X
    plane("WallRight", (RZ, 2 * RY), (RX, 0, RZ / 2), (0, -h, 0), wall)                # normal -X
    # The metal box, 0.8 x 0.5 x 0.6 m, turned 25 degrees.
    open_box("MetalBox", (0.8, 0.5, 0.6), (0.55, 0.35, 0.3), math.radians(25), steel)

    # The lights. A light's rotation turns its local frame; it lights its local -Z.
    area_light(sc, "RectLight", "RECTANGLE", 0.8, 0.5, 60.0, (1.0, 1.0, 1.0),
               (-0.5, 0.2, 2.45), rot([("Z", 35), ("X", 18), ("Y", -10)]), (1.5, 0.8, 1.0))
    area_light(sc, "DiskLight", "DISK", 0.25, None, 40.0, (1.0, 0.72, 0.45),
               (1.2, -0.7, 2.25), rot([("X", -25), ("Y", 15)]), (2.0, 2.0, 2.0))
    # Local -Z onto +X: turn 25 deg about the normal, then -90 deg about Y (maps local Z to -X).
    area_light(sc, "EllipseLight", "ELLIPSE", 0.8, 0.3, 30.0, (0.80, 0.90, 1.0),
               (-1.95, -0.4, 1.5), rot([("Z", 25), ("Y", -90)]), (1.0, 1.0, 1.0))

    add_camera(sc, CAMERA_NAME, (-1.7, -1.3, 1.6), (0.8, 0.9, 0.8))
    black_world(sc)
    return sc



def vec(v):
    return [float(x) for x in v]


def write_meshes(sc, out):
    """One OBJ per material: every mesh object's evaluated triangles in world coordinates, in
    Blender's winding (counter-clockwise about the face normal). Returns the JSON `meshes`."""
    dg = bpy.context.evaluated_depsgraph_get()
    by_mat = {}  # material name -> (material, [triangles as 3 world points])
    for ob in sc.objects:
        if ob.type != "MESH":
            continue
        ev = ob.evaluated_get(dg)
        me = ev.to_mesh()
        me.calc_loop_triangles()
        mw = ev.matrix_world
        if mw.to_3x3().determinant() <= 0:
            sys.exit(f"{ob.name}: mirrored object matrix (the winding would flip)")
        centre = sum((mw @ v.co for v in me.vertices), Vector()) / len(me.vertices)
        for t in me.loop_triangles:
            mat = me.materials[t.material_index] if me.materials else None
            if mat is None:
                sys.exit(f"{ob.name}: a face without a material")
            p = [mw @ me.vertices[i].co for i in t.vertices]
            n = (p[1] - p[0]).cross(p[2] - p[0])
            # Into the room: room quads face the room's centre, the box's faces away from its own.
            inward = (ROOM_CENTRE - p[0]).dot(n) > 0 if ob.name != "MetalBox" else (p[0] - centre).dot(n) > 0
            if not inward:
                sys.exit(f"{ob.name}: a triangle faces out of the room")
            by_mat.setdefault(mat.name, (mat, []))[1].append(p)
        ev.to_mesh_clear()
    meshes = []
    for name, (mat, tris) in sorted(by_mat.items()):
        fn = re.sub(r"[^A-Za-z0-9_-]", "_", name) + ".obj"
        with open(os.path.join(out, fn), "w") as f:
            f.write(f"# {name}: {len(tris)} triangles, world coordinates (Blender Z up, metres)\n")
            for tri in tris:
                for v in tri:
                    f.write(f"v {v.x:.9g} {v.y:.9g} {v.z:.9g}\n")
            for k in range(len(tris)):
                f.write(f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}\n")
        p = mat.node_tree.nodes["Principled BSDF"].inputs
        meshes.append({"file": fn, "material": {
            "albedo": vec(p["Base Color"].default_value[:3]),
            "metallic": float(p["Metallic"].default_value),
            "roughness": float(p["Roughness"].default_value),
            "specular": float(p["Specular IOR Level"].default_value),
            "ior": float(p["IOR"].default_value)}})
    return meshes


def light_json(ob):
    """A Blender area light as vdb_bake's `area_lights[]` entry (sizes times the object's scale
    along the light's axes, as Cycles applies it)."""
    ld = ob.data
    mw = ob.matrix_world
    cx, cy, cz = (mw.col[k].to_3d() for k in range(3))
    sx, sy = cx.length, cy.length
    u = ld.size * sx
    v = (ld.size_y if ld.shape in ("RECTANGLE", "ELLIPSE") else ld.size) * sy
    round_ = ld.shape in ("DISK", "ELLIPSE")
    if abs(u - v) <= 1e-9 * max(u, v):
        shape = "disk" if round_ else "square"
    else:
        shape = "ellipse" if round_ else "rectangle"
    j = {"name": ob.name,
         "position": vec(mw.translation),
         "direction": vec(-cz.normalized()),
         "x_axis": vec(cx.normalized()),
         "shape": shape,
         "size": u}
    if shape in ("rectangle", "ellipse"):
        j["size_y"] = v
    j["power"] = [float(ld.energy * c) for c in ld.color]
    return j


def camera_json(ob, w, h):
    cam = ob.data
    if cam.type != "PERSP" or cam.sensor_fit != "AUTO" or cam.shift_x or cam.shift_y:
        sys.exit(f"{ob.name}: only a perspective camera with sensor fit AUTO and no shift converts")
    mw = ob.matrix_world
    eye = mw.translation
    fwd = -mw.col[2].to_3d().normalized()
    up = mw.col[1].to_3d().normalized()
    # AUTO: `angle` spans the larger image side; vdb_bake's fov spans the shorter one.
    fov = 2.0 * math.atan(math.tan(cam.angle / 2) * min(w, h) / max(w, h))
    return {"name": ob.name, "eye": vec(eye), "target": vec(eye + fwd), "up": vec(up),
            "fov": math.degrees(fov)}


def write_scene(sc, args):
    scene = {"meters_per_unit": 1.0,
             "meshes": write_meshes(sc, args.out),
             "area_lights": [light_json(ob) for ob in sorted(sc.objects, key=lambda o: o.name)
                             if ob.type == "LIGHT"],
             "cameras": [camera_json(sc.camera, args.width, args.height)]}
    for ob in sc.objects:
        if ob.type == "LIGHT" and ob.data.type != "AREA":
            sys.exit(f"{ob.name}: only area lights are converted")
    path = os.path.join(args.out, "scene.json")
    with open(path, "w") as f:
        json.dump(scene, f, indent=2)
    return path


def main():
    args = parse_args()
    args.time_limit = 0.0  # build_room.setup_cycles: a fixed sample count
    os.makedirs(args.out, exist_ok=True)
    sc = build()
    setup_cycles(sc, args)
    print("wrote", write_scene(sc, args))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(os.path.abspath(args.out), "area_lights.blend"))
    if args.skip_render:
        return
    stem = args.tag or f"cycles_{args.samples}"
    exr = os.path.join(os.path.abspath(args.out), stem + ".exr")
    sc.render.filepath = exr
    t0 = time.time()
    bpy.ops.render.render(write_still=True)
    wall = time.time() - t0
    meta = {
        "exr": os.path.basename(exr), "wall_seconds": wall, "samples": sc.cycles.samples,
        "seed": sc.cycles.seed, "width": args.width, "height": args.height,
        "blender": bpy.app.version_string, "device": "CPU", "threads": sc.render.threads,
        "light_tree": bool(sc.cycles.use_light_tree),
        "settings": {"adaptive_sampling": False, "denoising": False, "clamp": 0, "filter_glossy": 0,
                     "light_threshold": 0, "max_bounces": 64, "caustics": True,
                     "pixel_filter": "BOX 1.0", "view_transform": "Standard", "world": "black"},
    }
    with open(os.path.join(args.out, stem + ".json"), "w") as f:
        json.dump(meta, f, indent=2)
    print(f"wrote {exr} in {wall:.1f} s")


if __name__ == "__main__":
    main()
