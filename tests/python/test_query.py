"""Cache.query on whole arrays against the C++ lookups: the module's answers (queryJob, in
parallel, straight into numpy) are bit-identical to a separate C++ program's single
CacheQuery::lookup per point (tests/python/query_points.cpp, which checks those against the
OpenVDB tree too); the filtered lookups, the arrays' checks, Cache.load/save and render."""
import os
import subprocess

import numpy as np
import pytest

import vdb_bake


def surface_points(scene_cache, count, seed=1):
    """Points in the Cornell box's bounding box (10 % beyond it too) with random unit normals:
    surfaces, empty space and points outside the grid."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(b) for b in scene_cache.scene.bounds)
    p = lo + (rng.random((count, 3)) * 1.2 - 0.1) * (hi - lo)
    # Half the points snapped onto the walls, floor and ceiling (x, y or z at the box's sides).
    axis = rng.integers(0, 3, count)
    side = rng.integers(0, 2, count)
    snap = rng.random(count) < 0.5
    p[snap, axis[snap]] = np.where(side[snap] == 0, lo[axis[snap]], hi[axis[snap]])
    n = rng.normal(size=(count, 3))
    # Snapped points look into the box (the lit side of its walls), 0.3 of noise off the axis;
    # the others anywhere.
    inward = np.zeros((count, 3))
    inward[np.arange(count), axis] = np.where(side == 0, 1.0, -1.0)
    n[snap] = inward[snap] + 0.3 * n[snap]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.ascontiguousarray(p, dtype=np.float32), np.ascontiguousarray(n, dtype=np.float32)


def test_query_of_a_whole_array_equals_the_cpp_lookups(cornell_bake, cornell_scene, tmp_path, query_helper):
    path = tmp_path / "cornell.vdb"
    cornell_bake.save(str(path))
    p, n = surface_points(cornell_bake, 200_000)
    p.tofile(tmp_path / "p.f32")
    n.tofile(tmp_path / "n.f32")
    run = subprocess.run([query_helper, str(path), str(tmp_path / "p.f32"), str(tmp_path / "n.f32"),
                          str(tmp_path / "e.f32")], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    expected = np.fromfile(tmp_path / "e.f32", dtype=np.float32).reshape(-1, 3)
    for cache in (cornell_bake, vdb_bake.Cache.load(str(path), cornell_scene), vdb_bake.Cache.load(str(path))):
        for threads in (1, 2, 0):
            e = cache.query(p, n, threads=threads)
            assert e.shape == (len(p), 3) and e.dtype == np.float32
            assert np.array_equal(e, expected), f"threads {threads}: {np.sum(np.any(e != expected, 1))} differ"
    lit = np.any(expected > 0, axis=1).mean()
    print(f"{len(p)} points, {lit:.1%} lit")
    assert lit > 0.2  # not a comparison of black with black


def test_query_writes_into_out_without_copies(cornell_bake):
    p, n = surface_points(cornell_bake, 10_000)
    out = np.full((len(p), 3), -1.0, dtype=np.float32)
    r = cornell_bake.query(p, n, out=out)
    assert r is out  # the same object: written in place
    assert np.array_equal(out, cornell_bake.query(p, n))


def test_filtered_queries_follow_the_filter(cornell_bake):
    p, n = surface_points(cornell_bake, 20_000)
    nearest = cornell_bake.query(p, n)
    tri = cornell_bake.query(p, n, filter="trilinear")
    # Trilinear is black only where nearest is (the voxel holding the point weighs >= 1/8).
    assert np.all(np.any(tri > 0, 1) | ~np.any(nearest > 0, 1))
    assert not np.array_equal(tri, nearest)
    # mip with footprints of one level-0 voxel and no bias reads level 0 only: trilinear.
    size = cornell_bake.info["voxel_size"]
    f = np.full(len(p), size, dtype=np.float32)
    assert np.array_equal(cornell_bake.query(p, n, filter="mip", footprints=f), tri)
    coarse = cornell_bake.query(p, n, filter="mip", footprints=f * 4)
    assert not np.array_equal(coarse, tri)
    assert np.array_equal(cornell_bake.query(p, n, filter="mip", footprints=f * 4, threads=1), coarse)


@pytest.mark.parametrize("bad, message", [
    (lambda p: p.astype(np.float64), "points: must be a C-contiguous (N, 3) float32 array, got float64 (100, 3)"),
    (lambda p: p[:, :2].copy(), "points: must be a C-contiguous (N, 3) float32 array, got float32 (100, 2)"),
    (lambda p: np.asfortranarray(p), "points: must be a C-contiguous (N, 3) float32 array, got float32 (100, 3) not C-contiguous"),
    (lambda p: p.tolist(), "points: must be a numpy array (N, 3) of float32"),
])
def test_query_refuses_other_arrays_by_message(cornell_bake, bad, message):
    p, n = surface_points(cornell_bake, 100)
    with pytest.raises(vdb_bake.UsageError) as e:
        cornell_bake.query(bad(p), n)
    assert str(e.value).startswith(message)


def test_query_option_errors(cornell_bake):
    p, n = surface_points(cornell_bake, 100)
    with pytest.raises(vdb_bake.UsageError, match=r"^normals: 99 rows for 100 points$"):
        cornell_bake.query(p, n[:99].copy())
    with pytest.raises(vdb_bake.UsageError, match=r"^filter mip: needs a footprint per point"):
        cornell_bake.query(p, n, filter="mip")
    with pytest.raises(vdb_bake.UsageError, match=r"^footprints: only used with filter mip, not nearest$"):
        cornell_bake.query(p, n, footprints=np.ones(100, np.float32))
    with pytest.raises(vdb_bake.UsageError, match=r"^filter"):
        cornell_bake.query(p, n, filter="cubic")


def test_info_stats_and_save_round_trip(cornell_bake, cornell_scene, tmp_path):
    info = cornell_bake.info
    assert info["cache_backend"] == "octree"
    assert info["photons"] == 50000 and info["seed"] == 3 and info["mip_levels"] == 2
    assert info["scene_hash"] == cornell_scene.content_hash
    assert info["resolution"] == 48 and info["voxel_size"] > 0
    stats = cornell_bake.stats  # the JSON of `bake --stats`
    assert stats["photons_emitted"] == 50000 and stats["voxels"] == info["voxels"]
    path = tmp_path / "c.vdb"
    cornell_bake.save(str(path), grid_style="houdini", half=True)
    loaded = vdb_bake.Cache.load(str(path), cornell_scene)
    assert loaded.info["photons"] == 50000 and loaded.info["mip_levels"] == 2
    p, n = surface_points(cornell_bake, 1000)
    # half floats: within half precision (11 bits)
    a, b = cornell_bake.query(p, n), loaded.query(p, n)
    assert np.allclose(a, b, rtol=2e-3, atol=1e-6)


def exr_pixels(path):
    """The pixels of an .exr as oiiotool --dumpdata prints them (9 decimals), (H, W, 3)."""
    out = subprocess.run(["oiiotool", "--dumpdata", str(path)], capture_output=True, text=True, check=True).stdout
    head, *rows = out.strip().splitlines()
    w, h = (int(x) for x in head.split(":")[1].split(",")[0].split(" x "))
    return np.array([[float(v) for v in r.split(":")[1].split()] for r in rows]).reshape(h, w, 3)


def test_render_returns_the_image_of_the_cli(cornell_bake, cornell_scene, tmp_path, cli):
    image = vdb_bake.render(cornell_scene, cornell_bake, mode="direct", spp=4, width=48, height=32,
                            output=str(tmp_path / "py.exr"))
    assert image.shape == (32, 48, 3) and image.dtype == np.float32
    assert np.isfinite(image).all() and image.mean() > 0
    # The CLI renders the same frame from the saved cache: the same pixels (idiff; the files'
    # headers differ by their time stamp), and they are the returned array's.
    cornell_bake.save(str(tmp_path / "c.vdb"))
    run = subprocess.run([cli, "render", str(cornell_scene.source), "--cache", str(tmp_path / "c.vdb"),
                          "--mode", "direct", "--spp", "4", "--width", "48", "--height", "32",
                          "-o", str(tmp_path / "cli.exr"), "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    same = subprocess.run(["idiff", "-fail", "0", "-warn", "0", str(tmp_path / "py.exr"), str(tmp_path / "cli.exr")],
                          capture_output=True, text=True)
    assert same.returncode == 0, same.stdout
    assert np.allclose(image, exr_pixels(tmp_path / "cli.exr"), rtol=1e-6, atol=1e-8)
    # The in-memory bake and the file give the same frame; a path-traced frame needs no cache.
    loaded = vdb_bake.Cache.load(str(tmp_path / "c.vdb"), cornell_scene)
    assert np.array_equal(vdb_bake.render(cornell_scene, loaded, mode="direct", spp=4, width=48, height=32), image)
    path = vdb_bake.render(cornell_scene, mode="path", spp=2, width=16, height=16, camera={
        "eye": (278, 273, -800), "target": (278, 273, 0), "fov": 39.3})
    assert path.shape == (16, 16, 3) and path.mean() > 0
