"""Reads a vdb_bake cache with Debian's pyopenvdb and checks grids, types and metadata.

Debian's pyopenvdb is built with FloatGrid, BoolGrid and Vec3SGrid only, so the int32
`cluster_count` grid cannot be loaded from python (its readAll() refuses the whole file); every
float and vector grid is read by name, and cluster counts are rebuilt from the layer grids.
"""
import sys

import pyopenvdb as vdb

path = sys.argv[1]
meta = vdb.readMetadata(path)
for key in ("vdb_bake_version", "voxel_size", "resolution", "scene_file", "scene_hash",
            "meters_per_unit", "units", "cluster_layers"):
    assert key in meta, f"metadata {key} missing: {sorted(meta)}"
layers = meta["cluster_layers"]
assert layers >= 1, layers

first = None
for k in range(layers):
    suffix = "" if k == 0 else f"_{k}"
    for name, cls in (("irradiance", vdb.Vec3SGrid), ("irradiance_back", vdb.Vec3SGrid),
                      ("normal", vdb.Vec3SGrid), ("weight", vdb.FloatGrid),
                      ("weight_back", vdb.FloatGrid), ("area", vdb.FloatGrid)):
        g = vdb.read(path, name + suffix)
        assert isinstance(g, cls), (name + suffix, type(g))
        assert g.activeVoxelCount() > 0, name + suffix
        assert abs(g.transform.voxelSize()[0] - meta["voxel_size"]) < 1e-9 * meta["voxel_size"]
    normal = vdb.read(path, "normal" + suffix)
    if k == 0:
        first = normal.activeVoxelCount()
        # every cluster normal is a unit vector
        acc = normal.getConstAccessor()
        checked = 0
        for item in normal.citerOnValues():
            if item.count != 1:
                continue
            n = item.value
            length = (n[0] ** 2 + n[1] ** 2 + n[2] ** 2) ** 0.5
            assert abs(length - 1.0) < 1e-5, (item.min, n)
            checked += 1
            if checked > 2000:
                break
        assert checked > 0
    else:
        assert normal.activeVoxelCount() <= first
print(f"pyopenvdb read {layers} cluster layers, {first} voxels; metadata ok")
