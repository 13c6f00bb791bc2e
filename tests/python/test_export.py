"""The module's export() and Cache.light_mesh (pipeline/export_job.h): what `vdb_bake export`
writes, and the same refusals as the CLI's, by message."""
import json
import struct

import numpy
import pytest

import vdb_bake
from conftest import CORNELL, cli_error


@pytest.fixture(scope="module")
def saved(tmp_path_factory, cornell_scene):
    path = tmp_path_factory.mktemp("export") / "c.vdb"
    vdb_bake.bake(cornell_scene, photons=20000, resolution=32, seed=1, output=str(path))
    return path


def test_export_writes_each_format_and_its_stats(saved, tmp_path):
    stats = {}
    vdb_bake.export(str(saved), str(CORNELL), str(tmp_path / "lit.glb"), stats=stats)
    data = (tmp_path / "lit.glb").read_bytes()
    assert data[:4] == b"glTF"
    doc = json.loads(data[20:20 + struct.unpack_from("<I", data, 12)[0]])
    assert doc["asset"]["extras"]["vdb_bake_light_scale"] == pytest.approx(stats["gltf"]["light_scale"])
    assert stats["format"] == "glb" and stats["output_triangles"] > stats["input_triangles"] == 32
    vdb_bake.export(str(saved), str(CORNELL), str(tmp_path / "lit.usda"), refine=False)
    assert (tmp_path / "lit.usda").read_text().startswith("#usda 1.0\n")
    vdb_bake.export(str(saved), output=str(tmp_path / "c.nvdb"), stats=str(tmp_path / "n.json"))
    assert json.loads((tmp_path / "n.json").read_text())["nanovdb"]["voxels"] > 0


@pytest.mark.parametrize("kwargs, args", [
    ({"tolerance": 0.1, "ext": ".nvdb", "scene": False}, ["--tolerance", "0.1"]),
    ({"tolerance": 0.0}, ["--tolerance", "0"]),
    ({"max_triangles": 0}, ["--max-triangles", "0"]),
    ({"filter": "mip"}, ["--filter", "mip"]),
    ({"ext": ".obj"}, []),
    ({"scene": False}, []),
    ({"lightmap_size": 2}, ["--lightmap-size", "2"]),
    ({"lightmap": False, "ext": ".usda"}, ["--no-lightmap"]),
    ({"lightmap": False, "lightmap_size": 64}, ["--no-lightmap", "--lightmap-size", "64"]),
])
def test_export_refuses_as_the_cli_does(saved, tmp_path, cli, kwargs, args):
    kwargs = dict(kwargs)
    out = str(tmp_path / ("x" + kwargs.pop("ext", ".glb")))
    scene = [str(CORNELL)] if kwargs.pop("scene", True) else []
    with pytest.raises(vdb_bake.Error) as e:
        vdb_bake.export(str(saved), *(scene or [None]), out, **kwargs)
    assert str(e.value) == cli_error(cli, "export", str(saved), *scene, "-o", out, *args)
    assert not list(tmp_path.iterdir())


def test_light_mesh_corners_are_the_query_over_pi(saved, cornell_scene):
    """On the scene's own triangles (no refinement, nearest lookups) each corner's light is the
    nearest query at a point a hundredth of a voxel inside its triangle, divided by pi."""
    cache = vdb_bake.Cache.load(str(saved), cornell_scene)
    v = numpy.array([[0, 0, 0], [556, 0, 0], [556, 0, 559.2], [0, 0, 559.2]], numpy.float32)
    t = numpy.array([[0, 2, 1], [0, 3, 2]], numpy.uint32)  # the floor, front side up (+y)
    r = cache.light_mesh(v, t, refine=False, filter="nearest")
    assert r["triangles"].shape == (2, 3) and r["light"].shape == (2, 3, 3)
    assert not r["back_side"].any()
    voxel = cache.info["voxel_size"]
    centre = v[t[0]].mean(axis=0)
    p = v[t[0]] + (centre - v[t[0]]) / numpy.linalg.norm(centre - v[t[0]], axis=1)[:, None] * 0.01 * voxel
    n = numpy.tile(numpy.array([0, 1, 0], numpy.float32), (3, 1))
    want = cache.query(numpy.ascontiguousarray(p, numpy.float32), n, filter="nearest") / numpy.pi
    assert numpy.allclose(r["light"][0], want, rtol=1e-5, atol=0)
    assert r["light"].max() > 0
    refined = cache.light_mesh(v, t)
    assert refined["stats"]["output_triangles"] > 2
    with pytest.raises(vdb_bake.Error, match=r"triangles\[1\]: vertex 7 out of range"):
        cache.light_mesh(v, numpy.array([[0, 1, 2], [0, 1, 7]], numpy.uint32))
