"""Outputs over inputs and values read from caches (issue #28), from Python: the same refusal,
with the same one-line message, as the CLI for the same input (the module goes through the
same jobs)."""
import math
import os
import struct
import subprocess

import pytest

import vdb_bake
from conftest import CORNELL, cli_error


def write_gltf(directory, name, bin_name):
    """A lit triangle whose positions are in the external buffer bin_name."""
    (directory / bin_name).write_bytes(struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0))
    (directory / name).write_text(
        '{"asset": {"version": "2.0"},'
        ' "buffers": [{"uri": "%s", "byteLength": 36}],'
        ' "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],'
        ' "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",'
        '   "min": [0, 0, 0], "max": [1, 1, 0]}],'
        ' "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],'
        ' "extensionsUsed": ["KHR_lights_punctual"],'
        ' "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 500}]}},'
        ' "nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}},'
        '   "translation": [0.2, 0.2, 1]}],'
        ' "scenes": [{"nodes": [0, 1]}], "scene": 0}' % bin_name)
    return str(directory / name)


def test_a_gltf_buffer_is_an_input(cli, tmp_path):
    gltf = write_gltf(tmp_path, "t.gltf", "data.vdb")
    buffer = str(tmp_path / "data.vdb")
    before = open(buffer, "rb").read()
    scene = vdb_bake.Scene.load(gltf)
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(scene, photons=1000, resolution=16, output=buffer)
    assert str(e.value) == cli_error(cli, "bake", gltf, "-o", buffer, "--photons", "1000", "--resolution", "16")
    assert str(e.value) == "output: " + buffer + " is also a buffer file of the scene's glTF"
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(scene, photons=1000, resolution=16, stats=buffer)
    assert str(e.value) == "stats: " + buffer + " is also a buffer file of the scene's glTF"
    assert open(buffer, "rb").read() == before
    assert sorted(os.listdir(tmp_path)) == ["data.vdb", "t.gltf"]


def test_two_names_of_one_output_are_refused(cli, cornell_scene, tmp_path):
    a, again = str(tmp_path / "a.png"), str(tmp_path) + "/./a.png"  # pathlib would drop the "."
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, mode="path", spp=1, width=8, height=8, output=[a, again])
    assert str(e.value) == cli_error(cli, "render", cornell_scene.source, "--mode", "path", "--spp", "1",
                                     "--width", "8", "--height", "8", "-o", a, "-o", again)
    assert str(e.value) == "output: " + again + " is also the file given to output " + a
    assert not list(tmp_path.iterdir())


def test_a_cache_with_nan_irradiance_is_refused(cli, cornell_scene, tmp_path):
    openvdb = pytest.importorskip("pyopenvdb")
    good = str(tmp_path / "c.vdb")
    vdb_bake.bake(cornell_scene, photons=2000, resolution=16, output=good)
    grids, meta = openvdb.readAll(good)
    # pyopenvdb writes a Python int as int32 metadata unless it needs 64 bits, and the cache's
    # photons and seed are int64: values beyond 2^31 keep their type (the load does not use them).
    meta["photons"], meta["seed"] = 2**40, 2**40 + 1
    for g in grids:
        if g.name == "irradiance":
            ijk = next(g.citerOnValues())["min"]
            g.getAccessor().setValueOn(ijk, (math.nan, 0.0, 0.0))
            irradiance = g
    bad = str(tmp_path / "bad.vdb")
    # With the grid's checksum kept, as when bits of the file flipped: the checksum refuses it.
    openvdb.write(bad, grids=grids, metadata=meta)
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Cache.load(bad)
    assert str(e.value) == "%s: grid 'irradiance' does not match its checksum (the file is corrupt: " \
                           "a value or its place in the grid changed after it was written)" % bad
    # Without it, as a tool that rewrites the grid writes it (or a cache older than checksums):
    # the value check names the voxel.
    del irradiance["vdb_bake_value_checksum"]
    openvdb.write(bad, grids=grids, metadata=meta)
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Cache.load(bad)
    assert str(e.value) == cli_error(cli, "render", cornell_scene.source, "--cache", bad, "-o",
                                     str(tmp_path / "i.png"), "--width", "8", "--height", "8")
    assert str(e.value) == "%s: grid 'irradiance' holds (nan, 0, 0) at voxel (%d, %d, %d) " \
                           "(expected finite numbers >= 0)" % ((bad,) + tuple(ijk))
    vdb_bake.Cache.load(good)  # the unmodified cache loads


def test_openimageio_is_loaded_only_to_write_an_image(tmp_path):
    """The module loads OpenImageIO (util/image_codec.h) when it first reads or writes an image,
    not at import: Blender imports it into a process with an OpenImageIO of its own, and a bake
    without textures should not pay for ~260 libraries. Checked in a fresh interpreter by its
    own memory map, before and after a render writes a PNG."""
    import subprocess
    import sys
    from conftest import CORNELL
    script = (
        "import vdb_bake\n"
        "def loaded():\n"
        "    maps = open('/proc/self/maps').read()\n"
        "    return ('libOpenImageIO' in maps, 'libvdb_bake_image' in maps)\n"
        "scene = vdb_bake.Scene.load(%r)\n"
        "cache = vdb_bake.bake(scene, photons=2000, resolution=16)\n"
        "print(loaded())\n"
        "vdb_bake.render(scene, cache, output=%r, width=8, height=8, spp=1, mode='direct')\n"
        "print(loaded())\n" % (str(CORNELL), str(tmp_path / "a.png")))
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=dict(os.environ))
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["(False,", "False)", "(True,", "True)"], run.stdout
    assert (tmp_path / "a.png").stat().st_size > 0


def test_a_path_that_is_only_the_extension_is_named_so(cli, cornell_bake, tmp_path):
    """Cache.save('.vdb') said "'.vdb' must end in .vdb": a name that is only the extension has
    none (a hidden file's name); the CLI's -o says the same."""
    with pytest.raises(vdb_bake.UsageError) as e:
        cornell_bake.save(str(tmp_path / ".vdb"))
    assert str(e.value).startswith("save: " + str(tmp_path / ".vdb") + " has no file name before .vdb ("), str(e.value)
    from conftest import CORNELL
    assert cli_error(cli, "voxelize", str(CORNELL), "-o", str(tmp_path / ".vdb")) == \
        "output: " + str(tmp_path / ".vdb") + " has no file name before .vdb (the cache is an OpenVDB file)"
    assert not list(tmp_path.iterdir())


def test_bake_reads_the_voxels_of_vdb_bake_voxelize_with_the_same_bits(cornell_scene, cli, tmp_path):
    """bake(voxels=) as --voxels: the unlit cache of `vdb_bake voxelize` read instead of
    voxelizing gives the voxelizing bake (the same info, the same irradiance everywhere; the
    C++ test Shards.VoxelizeOnce... compares the grids), with the file's grid when resolution is None;
    a bake given as voxels is refused with the CLI's message."""
    vox = tmp_path / "v.vdb"
    subprocess.run([cli, "voxelize", str(CORNELL), "-o", str(vox), "--resolution", "24", "--quiet"],
                   check=True)
    a = vdb_bake.bake(cornell_scene, photons=20000, resolution=24, seed=3, threads=1,
                      output=str(tmp_path / "a.vdb"))
    b = vdb_bake.bake(cornell_scene, photons=20000, seed=3, threads=1, voxels=str(vox),
                      output=str(tmp_path / "b.vdb"))
    assert a.info == b.info
    # Irradiance at a grid of points on the floor, the back wall and the ceiling, from the
    # files: exactly equal (the same clusters and sums, or the lookups would differ somewhere).
    import numpy
    u = numpy.linspace(20.0, 530.0, 40, dtype=numpy.float32)
    uu, vv = [x.ravel() for x in numpy.meshgrid(u, u)]
    zero, top, back = numpy.zeros_like(uu), numpy.full_like(uu, 548.8), numpy.full_like(uu, 559.2)
    points = numpy.concatenate([numpy.stack([uu, zero, vv], 1), numpy.stack([uu, vv, back], 1),
                                numpy.stack([uu, top, vv], 1)]).astype(numpy.float32)
    n = len(uu)
    normals = numpy.concatenate([numpy.tile([0, 1, 0], (n, 1)), numpy.tile([0, 0, -1], (n, 1)),
                                 numpy.tile([0, -1, 0], (n, 1))]).astype(numpy.float32)
    ea = vdb_bake.Cache.load(str(tmp_path / "a.vdb")).query(points, normals)
    eb = vdb_bake.Cache.load(str(tmp_path / "b.vdb")).query(points, normals)
    assert numpy.count_nonzero(ea) > 0.9 * ea.size
    assert numpy.array_equal(ea, eb)
    expected = cli_error(cli, "bake", str(CORNELL), "-o", str(tmp_path / "c.vdb"), "--voxels",
                         str(tmp_path / "a.vdb"))
    assert "not a bake" in expected
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.bake(cornell_scene, photons=1000, voxels=str(tmp_path / "a.vdb"))
    assert str(e.value) == expected
    assert not (tmp_path / "c.vdb").exists()
