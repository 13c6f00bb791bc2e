"""Reads a vdb_bake cache with MIP levels whole with Debian's pyopenvdb (readAll; see
read_with_pyopenvdb.py): every level's grids, cluster_count_mipL included (float), each on its own
transform — voxel size 2^L voxel_size, voxel (0,0,0) centred at origin + voxel_size (2^L - 1)/2
— and sum(area) per level equal to level 0's (a coarse voxel's area is its children's)."""
import sys

import pyopenvdb as vdb

path = sys.argv[1]
all_grids, meta = vdb.readAll(path)
by_name = {g.name: g for g in all_grids}
levels = meta["mip_levels"]
assert levels >= 1, f"no MIP levels in {path}"
s = meta["voxel_size"]
area0 = by_name["area"]
origin0 = area0.transform.indexToWorld((0, 0, 0))


def total_area(suffix):
    total = 0.0
    for k in range(meta["cluster_layers" if not suffix else f"mip{suffix[4:]}_cluster_layers"]):
        layer = "" if k == 0 else f"_{k}"
        for item in by_name["area" + layer + suffix].citerOnValues():
            assert item.count == 1  # vdb_bake writes voxels, never tiles
            total += item.value
    return total


a0 = total_area("")
for level in range(1, levels + 1):
    suffix = f"_mip{level}"
    assert abs(meta[f"mip{level}_voxel_size"] - s * 2 ** level) < 1e-9 * s
    for name, cls in (("irradiance", vdb.Vec3SGrid), ("irradiance_back", vdb.Vec3SGrid),
                      ("normal", vdb.Vec3SGrid), ("weight", vdb.FloatGrid),
                      ("weight_back", vdb.FloatGrid), ("area", vdb.FloatGrid),
                      ("cluster_count", vdb.FloatGrid)):
        g = by_name[name + suffix]
        assert isinstance(g, cls), (name + suffix, type(g))
        assert g.activeVoxelCount() > 0, name + suffix
        assert abs(g.transform.voxelSize()[0] - s * 2 ** level) < 1e-9 * s, name + suffix
        o = g.transform.indexToWorld((0, 0, 0))
        want = [c + s * (2 ** level - 1) / 2 for c in origin0]
        assert max(abs(o[i] - want[i]) for i in range(3)) < 1e-6 * s, (name + suffix, o, want)
        assert g.metadata["mip_level"] == level, g.metadata.get("mip_level")
    al = total_area(suffix)
    assert abs(al - a0) < 1e-4 * a0, (level, al, a0)
print(f"pyopenvdb readAll: {len(all_grids)} grids, {levels} MIP levels; transforms and areas ok")
