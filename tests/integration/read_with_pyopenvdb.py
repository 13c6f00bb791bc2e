"""Reads a vdb_bake cache whole with Debian's pyopenvdb (readAll) and checks grids, types,
metadata and values.

Usage: read_with_pyopenvdb.py FILE.vdb [--lit MATERIALS.mtl] [--color-grid NAME] [--half]

Debian's pyopenvdb is built with FloatGrid, BoolGrid and Vec3SGrid only; its readAll() refuses a
whole file holding any other grid type. From cache_format 2 on every grid of a cache is float or
vec3s (`cluster_count` is a float grid: docs/CACHE_FORMAT.md), so readAll must succeed, and the
cluster counts must equal the number of layer grids active in each voxel.

With --lit (a bake, not an unlit voxelization) the display grids are checked against the bake's
own cache grids and the scene's materials: on every voxel with one cluster, `emission` =
albedo/pi times the irradiance of the brighter side, the albedo (grid `color`/`Cd`) is one of
the .mtl file's Kd values (or, where two materials share a cluster, an average of them).
"""
import argparse
import math

import pyopenvdb as vdb

ap = argparse.ArgumentParser()
ap.add_argument("path")
ap.add_argument("--lit", metavar="MTL", help="materials of the baked scene (.mtl)")
ap.add_argument("--color-grid", default="color")
ap.add_argument("--half", action="store_true", help="the file was written with --half")
args = ap.parse_args()
path = args.path
# half floats keep 11 significant bits
rel = 2e-3 if args.half else 1e-5

all_grids, meta = vdb.readAll(path)
by_name = {g.name: g for g in all_grids}
assert len(by_name) == len(all_grids), "two grids share a name"
assert meta == vdb.readMetadata(path)
assert meta["cache_format"] == 2, meta.get("cache_format")
for key in ("vdb_bake_version", "emission_grid", "voxel_size", "resolution", "scene_file", "scene_hash",
            "meters_per_unit", "units", "irradiance_units", "radiance_units", "length_units",
            "cluster_layers", "photons", "radius", "kernel_h", "seed", "kernel", "grid_style",
            "color_grid", "density_value", "half_float", "command_line"):
    assert key in meta, f"metadata {key} missing: {sorted(meta)}"
assert meta["irradiance_units"] == "W/m^2", meta["irradiance_units"]
assert meta["length_units"] == "world units", meta["length_units"]
assert meta["command_line"].startswith("vdb_bake "), meta["command_line"]
assert meta["half_float"] == args.half, meta["half_float"]
assert meta["color_grid"] == args.color_grid, meta["color_grid"]
layers = meta["cluster_layers"]
assert layers >= 1, layers
voxel = meta["voxel_size"]

first = None
grids = {}
for k in range(layers):
    suffix = "" if k == 0 else f"_{k}"
    for name, cls in (("irradiance", vdb.Vec3SGrid), ("irradiance_back", vdb.Vec3SGrid),
                      ("normal", vdb.Vec3SGrid), ("weight", vdb.FloatGrid),
                      ("weight_back", vdb.FloatGrid), ("area", vdb.FloatGrid)):
        g = by_name[name + suffix]
        assert isinstance(g, cls), (name + suffix, type(g))
        assert g.activeVoxelCount() > 0, name + suffix
        assert abs(g.transform.voxelSize()[0] - voxel) < 1e-9 * voxel
        grids[name + suffix] = g
    normal = grids["normal" + suffix]
    if k == 0:
        first = normal.activeVoxelCount()
        # every cluster normal is a unit vector
        checked = 0
        for item in normal.citerOnValues():
            if item.count != 1:
                continue
            n = item.value
            length = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5
            assert abs(length - 1.0) < max(1e-5, rel), (item.min, n)
            checked += 1
            if checked > 2000:
                break
        assert checked > 0
    else:
        assert normal.activeVoxelCount() <= first

# cluster_count: a float grid of whole numbers, the count of layers active in each voxel.
count = by_name["cluster_count"]
assert isinstance(count, vdb.FloatGrid), type(count)
assert count.activeVoxelCount() == first, (count.activeVoxelCount(), first)
layer_acc = [grids["normal" + ("" if k == 0 else f"_{k}")].getConstAccessor() for k in range(layers)]
histogram = {}
for item in count.citerOnValues():
    assert item.count == 1  # voxels, never tiles
    n = item.value
    assert n == int(n) and 1 <= n <= layers, (item.min, n)
    active = sum(1 for acc in layer_acc if acc.isValueOn(item.min))
    assert active == n, (item.min, n, active)
    histogram[int(n)] = histogram.get(int(n), 0) + 1
assert sum(histogram.values()) == first

# Display grids: a fog-volume shell and an invariant colour on exactly the cache's voxels, in
# the cache's transform (world space).
density = by_name["density"]
color = by_name["emission"]            # outgoing radiance
albedo = by_name[args.color_grid]      # color / Cd: the albedo (scattering colour)
assert "albedo" not in by_name         # the cache_format 1 name of the albedo grid
assert meta["emission_grid"] == "emission", meta["emission_grid"]
assert isinstance(density, vdb.FloatGrid) and density.gridClass == vdb.GridClass.FOG_VOLUME
assert density.name == "density" and density.metadata["name"] == "density"
for g in (color, albedo):
    assert isinstance(g, vdb.Vec3SGrid), type(g)
    assert g.vectorType == vdb.VectorType.INVARIANT, g.vectorType
    assert g.gridClass == vdb.GridClass.UNKNOWN, g.gridClass
assert albedo.name == args.color_grid
origin = grids["normal"].transform.indexToWorld((0, 0, 0))
for g in (density, color, albedo):
    assert g.activeVoxelCount() == first, (g.name, g.activeVoxelCount(), first)
    assert g.evalActiveVoxelBoundingBox() == grids["normal"].evalActiveVoxelBoundingBox()
    assert g.transform.voxelSize() == grids["normal"].transform.voxelSize()
    assert g.transform.indexToWorld((0, 0, 0)) == origin
    assert g.transform.indexToWorld((3, 5, 7)) == grids["normal"].transform.indexToWorld((3, 5, 7))
shell = meta["density_value"]
assert abs(shell - 3.0 / voxel) < rel * shell, (shell, voxel)
for item in density.citerOnValues():
    assert abs(item.value - shell) <= rel * shell, item.value

if args.lit:
    kd = []
    for line in open(args.lit):
        f = line.split()
        if f and f[0] == "Kd":
            kd.append(tuple(float(x) for x in f[1:4]))
    assert kd, args.lit
    irr, back = grids["irradiance"].getConstAccessor(), grids["irradiance_back"].getConstAccessor()
    second = grids["normal_1"].getConstAccessor() if layers > 1 else None
    alb = albedo.getConstAccessor()

    def lum(c):
        return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]

    single = lit = pure = 0
    for item in color.citerOnValues():
        if item.count != 1:
            continue
        ijk = item.min
        if second is not None and second.isValueOn(ijk):
            continue  # two or more clusters: an area average of several
        single += 1
        e_front, e_back = irr.getValue(ijk), back.getValue(ijk)
        e = e_back if lum(e_back) > lum(e_front) else e_front
        a = alb.getValue(ijk)
        for c in range(3):
            want = a[c] / math.pi * e[c]
            assert abs(item.value[c] - want) <= rel * max(want, 1e-3), (ijk, item.value, a, e)
        if lum(e) > 0:
            lit += 1
        if any(all(abs(a[c] - m[c]) <= rel for c in range(3)) for m in kd):
            pure += 1
        else:  # a mixture: inside the materials' range
            for c in range(3):
                assert min(m[c] for m in kd) - rel <= a[c] <= max(m[c] for m in kd) + rel, (ijk, a)
    assert single > first // 2, (single, first)
    assert lit > single * 9 // 10, (lit, single)
    assert pure > single * 8 // 10, (pure, single)
    print(f"pyopenvdb: {single} single-cluster voxels: emission = albedo/pi * E, {pure} of one material")
print(f"pyopenvdb readAll: {len(all_grids)} grids, {layers} cluster layers, {first} voxels "
      f"(clusters per voxel {dict(sorted(histogram.items()))}), display grids density + emission + "
      f"{args.color_grid}; metadata ok")
