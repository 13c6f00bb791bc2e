"""The Blender add-on reads a bake's file metadata without OpenVDB
(tools/blender/vdb_bake_addon/vdb_meta.py); this checks it against Debian's pyopenvdb on real
files: the same keys and values, and a one-line refusal of a file that is not a VDB.
Usage: addon_vdb_meta_test.py FILE.vdb [FILE.vdb ...]   (system python3 with pyopenvdb)"""
import os
import sys

import pyopenvdb as vdb

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "../../tools/blender/vdb_bake_addon"))
import vdb_meta  # noqa: E402

for path in sys.argv[1:]:
    ours, theirs = vdb_meta.read_file_metadata(path), vdb.readMetadata(path)
    assert sorted(ours) == sorted(theirs), (path, sorted(set(ours) ^ set(theirs)))
    for k, v in theirs.items():
        if isinstance(v, float):  # pyopenvdb gives float and double metadata as python floats
            assert abs(ours[k] - v) <= 1e-6 * abs(v), (path, k, ours[k], v)
        else:
            assert ours[k] == v and type(ours[k]) is type(v), (path, k, ours[k], v)
    print(f"{path}: {len(ours)} metadata keys as pyopenvdb reads them")
try:
    vdb_meta.read_file_metadata(__file__)
except vdb_meta.VdbMetadataError as e:
    assert str(e) == f"{__file__}: not an OpenVDB file", str(e)
else:
    raise AssertionError("a python file was read as a VDB")
