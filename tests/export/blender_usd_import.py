"""vdb_bake's USD stages (tests/export/make_usd_stages.sh) imported by Blender's own USD importer
(bpy.ops.wm.usd_import, Blender as a Python module: scripts/install-bpy.sh). For each stage: the
mesh arrives with the scene's triangles and a material slot per scene material (named as the
materials' prims), in metres and Z-up (Blender applies the stage's metersPerUnit and upAxis: the
Cornell box, 556 mm wide and 549 mm high in its Y-up millimetres, is 0.556 m along Blender's X and
0.549 m along its Z); the volume object arrives and its grids load from the .vdb the stage names
(density, emission and the colour grid, `color` or `Cd`); the textured stage's base-colour image
is the PNG beside it; the lit stage's baked-light primvars (vdb_bake:light, displayColor) arrive
as colour attributes of the face corners. Usage: blender_usd_import.py WORK"""
import os
import pathlib
import json
import re
import sys

import bpy
from mathutils import Vector

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def triangles_of(facts):
    return int(re.search(r"(\d+) triangles", facts.read_text()).group(1))


def import_stage(usda):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.wm.usd_import(filepath=str(usda), import_textures_mode="IMPORT_NONE")
    check(result == {"FINISHED"}, f"{usda.name}: usd_import returned {result}")
    bpy.context.view_layer.update()
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    volumes = [o for o in bpy.data.objects if o.type == "VOLUME"]
    return meshes, volumes


def world_extent(obj):
    corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    return hi - lo


def check_stage(usda, vdb, facts, materials, color_grid):
    name = usda.name
    meshes, volumes = import_stage(usda)
    check(len(meshes) == 1, f"{name}: {len(meshes)} mesh objects")
    if meshes:
        mesh = meshes[0].data
        triangles = triangles_of(facts)
        check(len(mesh.polygons) == triangles,
              f"{name}: {len(mesh.polygons)} faces, the scene has {triangles} triangles")
        slots = sorted(s.material.name for s in meshes[0].material_slots if s.material)
        check(slots == sorted(materials), f"{name}: material slots {slots}")
        used = {p.material_index for p in mesh.polygons}
        check(len(used) == len(materials), f"{name}: faces use {len(used)} slots")
    check(len(volumes) == 1, f"{name}: {len(volumes)} volume objects")
    if volumes:
        volume = volumes[0].data
        check(os.path.samefile(bpy.path.abspath(volume.filepath), vdb),
              f"{name}: the volume reads {volume.filepath}, not {vdb}")
        check(volume.grids.load(), f"{name}: the grids load ({volume.grids.error_message})")
        grids = {g.name for g in volume.grids}
        for want in ("density", "emission", color_grid):
            check(want in grids, f"{name}: grid {want} in {sorted(grids)}")
    print(f"{name}: meshes {[m.name for m in meshes]}, volumes {[v.name for v in volumes]}, "
          f"grids {sorted(g.name for g in volumes[0].data.grids) if volumes else []}")
    return meshes, volumes


def check_lit(usda):
    """The baked-light primvars (the values usd-core read) arrive as colour attributes
    on the face corners, in the stage's corner order."""
    meshes, _ = import_stage(usda)
    if not meshes:
        check(False, f"{usda.name}: no mesh")
        return
    mesh = meshes[0].data
    for name in ("vdb_bake:light", "displayColor"):
        a = mesh.color_attributes.get(name)
        check(a is not None and a.domain == "CORNER" and a.data_type == "FLOAT_COLOR",
              f"{usda.name}: colour attribute {name} on the corners "
              f"({[(c.name, c.domain, c.data_type) for c in mesh.color_attributes]})")
    light = mesh.color_attributes.get("vdb_bake:light")
    if light is None:
        return
    # The values usd-core read from the stage (usd.usd_core writes them).
    values_file = usda.parent / "light_values.json"
    if not values_file.exists():
        check(False, f"{values_file}: missing (usd.usd_core writes it)")
        return
    values = json.loads(values_file.read_text())
    check(len(values) == len(mesh.loops), f"{usda.name}: {len(mesh.loops)} corners, the stage "
          f"has {len(values)}")
    worst = 0.0
    for poly in mesh.polygons:
        for k in range(3):
            want = values[3 * poly.index + k]
            got = light.data[poly.loop_start + k].color
            worst = max(worst, max(abs(got[i] - want[i]) for i in range(3)))
    check(worst <= 1e-6 * max(1.0, max(max(v) for v in values)),
          f"{usda.name}: vdb_bake:light differs from the stage's by {worst}")
    print(f"{usda.name}: vdb_bake:light and displayColor on {len(mesh.loops)} corners")


def main(work):
    meshes, volumes = check_stage(work / "cornell.usda", work / "cornell.vdb",
                                  work / "cornell.facts", ["green", "light", "red", "white"],
                                  "color")
    if meshes:
        ext = world_extent(meshes[0])
        print("cornell: mesh extent in Blender (m):", tuple(round(e, 4) for e in ext))
        check(abs(ext.x - 0.556) < 0.002 and abs(ext.z - 0.5488) < 0.002 and
              abs(ext.y - 0.5592) < 0.002, f"cornell: extent {tuple(ext)} (metres, Z-up)")
    if meshes and volumes:
        # The volume lies on the mesh: the same transform from the stage to Blender.
        same = all(abs(a - b) < 1e-6 for ra, rb in zip(meshes[0].matrix_world,
                                                       volumes[0].matrix_world)
                   for a, b in zip(ra, rb))
        check(same, "cornell: the mesh and the volume have the same transform")
    check_lit(work / "lit" / "cornell_lit.usda")
    check_stage(work / "stages" / "cornell_houdini.usda", work / "bakes" / "cornell_houdini.vdb",
                work / "cornell_houdini.facts", ["green", "light", "red", "white"], "Cd")
    textured = work / "textured"
    check_stage(textured / "textured.usda", textured / "textured.vdb", work / "textured.facts",
                ["_1st_coat_paint", "odd__name_____m__t_", "wood_grain", "wood_grain_2"], "color")
    images = [i for i in bpy.data.images if i.source == "FILE"]
    check(len(images) == 1, f"textured: images {[i.filepath for i in images]}")
    if images:
        path = bpy.path.abspath(images[0].filepath)
        check(os.path.exists(path) and
              os.path.samefile(path, textured / "tex dir" / "wood grain.png"),
              f"textured: the image is {path}")
        check(tuple(images[0].size) == (4, 4), f"textured: image size {tuple(images[0].size)}")
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    print(f"blender_usd_import: all checks passed (Blender {bpy.app.version_string})")
    return 0


if __name__ == "__main__":
    sys.exit(main(pathlib.Path(sys.argv[-1])))
