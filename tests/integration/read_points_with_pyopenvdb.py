"""What Debian's pyopenvdb makes of vdb_bake's point files (photon dump, kd-tree photon-map
bakes): they hold one OpenVDB PointDataGrid, a grid type Debian's python3-openvdb (FloatGrid,
BoolGrid, Vec3SGrid only) has no binding for, so readAll() refuses the file naming that type;
the file metadata is readable on its own. docs/CACHE_FORMAT.md, "Reading it elsewhere", says so
and why the points stay PointDataGrids. This test fails, so the docs get updated, the day the
distribution's pyopenvdb reads them.

Usage: read_points_with_pyopenvdb.py FILE.vdb KEY [KEY ...]   (metadata keys the file must have)
"""
import sys

import pyopenvdb as vdb

path, keys = sys.argv[1], sys.argv[2:]
meta = vdb.readMetadata(path)
for key in keys:
    assert key in meta, f"metadata {key} missing: {sorted(meta)}"
assert meta["vdb_bake_version"], meta
try:
    vdb.readAll(path)
except TypeError as e:
    assert "Tree_ptdataidx32_5_4_3 is not a supported OpenVDB grid type" in str(e), str(e)
    print(f"pyopenvdb: readAll refuses the PointDataGrid ({e}); metadata {len(meta)} keys ok")
else:
    raise AssertionError("readAll read a PointDataGrid: update docs/CACHE_FORMAT.md")
