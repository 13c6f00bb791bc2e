"""What issue #28's closing sweep of the module found: every argument of a wrong type, None or a
bool for a number is a vdb_bake.UsageError naming the argument (pybind11's typed parameters gave
a many-line TypeError, or took True as 1), and values the CLI cannot be given (a NUL in a path, a
voxel size of 0, an empty camera name, a cache that is a FIFO) are refused, not read as another
file or as the default."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vdb_bake
from conftest import cli_error

V = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
T = np.uint32([[0, 1, 2]])
LIGHT = [{"position": (0, 0, 1), "power": (1, 1, 1)}]
VIEW = dict(width=4, height=4, spp=1)


@pytest.mark.parametrize("kwargs, message", [
    (dict(photons=True), r"^photons: must be a whole number \(int\), got bool$"),
    (dict(photons=1.5), r"^photons: must be a whole number \(int\), got float$"),
    (dict(photons=None), r"^photons: must be a whole number \(int\), got NoneType$"),
    (dict(photons=2**64), r"^photons: out of range$"),
    (dict(seed=True), r"^seed: must be a whole number \(int\), got bool$"),
    (dict(max_depth=2**31), r"^max_depth: out of range$"),
    (dict(threads="2"), r"^threads: must be a whole number \(int\), got str$"),
    (dict(radius=None), r"^radius: must be a number, got NoneType$"),
    (dict(radius="1"), r"^radius: must be a number, got str$"),
    (dict(target_error=True), r"^target_error: must be a number, got bool$"),
    (dict(output="o.vdb", half=1), r"^half: must be True or False, got int$"),
    (dict(output="o.vdb", half="yes"), r"^half: must be True or False, got str$"),
    (dict(progress=5), r"^progress: must be None or callable as progress\(stage, done, total\), got int$"),
])
def test_bake_arguments_of_a_wrong_type_are_named(cornell_scene, tmp_path, kwargs, message):
    if "output" in kwargs:
        kwargs["output"] = str(tmp_path / kwargs["output"])
    with pytest.raises(vdb_bake.UsageError, match=message):
        vdb_bake.bake(cornell_scene, **{"photons": 1000, "resolution": 8, **kwargs})
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("kwargs, message", [
    (dict(spp=True), r"^spp: must be a whole number \(int\), got bool$"),
    (dict(width=None), r"^width: must be a whole number \(int\), got NoneType$"),
    (dict(height=2**31), r"^height: out of range$"),
    (dict(seed=1.5), r"^seed: must be a whole number \(int\), got float$"),
    (dict(mode=None), r"^mode: must be a str, got NoneType$"),
    (dict(filter=5), r"^filter: must be a str, got int$"),
    (dict(half=None), r"^half: must be True or False, got NoneType$"),
    (dict(threads=True), r"^threads: must be a whole number \(int\), got bool$"),
    (dict(camera=""), r"^camera: must not be empty \(a camera name, or None for the scene's first\)$"),
    (dict(progress="x"), r"^progress: must be None or callable as progress\(stage, done, total\), got str$"),
])
def test_render_arguments_of_a_wrong_type_are_named(cornell_bake, cornell_scene, kwargs, message):
    with pytest.raises(vdb_bake.UsageError, match=message):
        vdb_bake.render(cornell_scene, cornell_bake, **{**VIEW, **kwargs})


def test_scene_and_cache_arguments_of_a_wrong_type_are_named(cornell_bake, cornell_scene, tmp_path):
    with pytest.raises(vdb_bake.UsageError, match=r"^scene: must be a vdb_bake.Scene, got str$"):
        vdb_bake.bake(cornell_scene.source, photons=1000)
    with pytest.raises(vdb_bake.UsageError, match=r"^cache: must be a vdb_bake.Cache or None, got Scene$"):
        vdb_bake.render(cornell_scene, cornell_scene, **VIEW)
    path = str(tmp_path / "c.vdb")
    with pytest.raises(vdb_bake.UsageError, match=r"^half: must be True or False, got int$"):
        cornell_bake.save(path, half=1)
    with pytest.raises(vdb_bake.UsageError, match=r"^grid_style: must be a str, got NoneType$"):
        cornell_bake.save(path, grid_style=None)
    assert not list(tmp_path.iterdir())
    cornell_bake.save(path, half=np.bool_(False))
    with pytest.raises(vdb_bake.UsageError, match=r"^scene: must be a vdb_bake.Scene, got str$"):
        vdb_bake.Cache.load(path, "x")
    with pytest.raises(vdb_bake.UsageError, match=r"^knn: must be a whole number \(int\), got bool$"):
        vdb_bake.Cache.load(path, cornell_scene, knn=True)
    with pytest.raises(vdb_bake.UsageError, match=r"^progress: must be None or callable"):
        vdb_bake.Cache.load(path, progress=3)
    p, n = np.float32([[278, 1, 278]]), np.float32([[0, 1, 0]])
    with pytest.raises(vdb_bake.UsageError, match=r"^filter: must be a str, got NoneType$"):
        cornell_bake.query(p, n, filter=None)
    with pytest.raises(vdb_bake.UsageError, match=r"^mip_bias: must be a number, got str$"):
        cornell_bake.query(p, n, mip_bias="1")
    with pytest.raises(vdb_bake.UsageError, match=r"^threads: must be a whole number \(int\), got bool$"):
        cornell_bake.query(p, n, threads=True)


def test_from_arrays_refuses_what_is_no_list_no_array_or_no_text():
    cases = [
        (dict(vertices=None), r"^vertices: must be a numpy array \(N, 3\) of float32$"),
        (dict(vertices=[[0, 0, 0]]), r"^vertices: must be a numpy array \(N, 3\) of float32$"),
        (dict(materials=5), r"^materials: must be a list of dicts, got int$"),
        (dict(point_lights=None), r"^point_lights: must be a list of dicts, got NoneType$"),
        (dict(cameras={"eye": (0, 0, 1)}), r"^cameras: must be a list of dicts, got dict$"),
        (dict(materials=[{"albedo": (True, False, True)}]), r"^materials\[0\].albedo\[0\]: must be a number, got bool$"),
        (dict(environment="white"), r"^environment: must be 3 numbers, got str$"),
        (dict(name="a\udcffb"), r"^name: not valid text \(it holds a lone surrogate\)$"),
        (dict(materials=[{"name": "m\udce9"}]), r"^materials\[0\].name: not valid text \(it holds a lone surrogate\)$"),
    ]
    for kwargs, message in cases:
        args = dict(vertices=V, triangles=T, point_lights=LIGHT)
        args.update(kwargs)
        with pytest.raises(vdb_bake.UsageError, match=message):
            vdb_bake.Scene.from_arrays(**args)
    s = vdb_bake.Scene.from_arrays(V, T, point_lights=LIGHT, materials=[{"albedo": np.float32([0.5, 0.5, 0.5])}])
    assert s.triangle_count == 1


def test_a_nul_in_a_path_is_refused_not_cut(cornell_scene, tmp_path):
    # The library's paths are C strings: Scene.load said "a" and bake wrote the file 'a'.
    with pytest.raises(vdb_bake.UsageError, match=r"^path: contains a NUL byte$"):
        vdb_bake.Scene.load(str(tmp_path / "a\0b.json"))
    with pytest.raises(vdb_bake.UsageError, match=r"^output: contains a NUL byte$"):
        vdb_bake.bake(cornell_scene, photons=1000, resolution=8, output=str(tmp_path / "a\0.vdb"))
    with pytest.raises(vdb_bake.UsageError, match=r"^output\[1\]: contains a NUL byte$"):
        vdb_bake.render(cornell_scene, mode="path", output=[str(tmp_path / "a.png"), b"b\0.png"], **VIEW)
    assert not list(tmp_path.iterdir())


def test_a_voxel_size_of_zero_is_refused_as_by_the_cli(cli, cornell_scene, tmp_path):
    # 0 was the library's "from --resolution": bake(voxel_size=0) baked at resolution 256.
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(cornell_scene, photons=1000, voxel_size=0, output=str(tmp_path / "o.vdb"))
    assert str(e.value) == "--voxel-size: must be a positive finite number"
    # The CLI's flag parser refuses it before the library does, naming the same flag.
    assert cli_error(cli, "bake", cornell_scene.source, "-o", str(tmp_path / "o.vdb"),
                     "--voxel-size", "0") == "--voxel-size: must be > 0"
    assert not list(tmp_path.iterdir())


def test_a_normal_that_is_not_unit_is_refused(cornell_bake):
    # The lookup clamps the components to [-1, 1]: (5, 1, 0) was read as (1, 1, 0) and a normal
    # of length 1e-30 as none (black), silently.
    p = np.float32([[278, 1, 278]])
    for n, shown in [((0, 5, 1), r"\(0, 5, 1\) is not a unit vector \(length 5.09902"),
                     ((0, 1e-30, 0), r"\(0, 1e-30, 0\) is not a unit vector \(length 1e-30"),
                     ((0, 0.9, 0), r"\(0, 0.9, 0\) is not a unit vector \(length 0.9")]:
        with pytest.raises(vdb_bake.UsageError, match=r"^normals\[0\]: " + shown + r"; normalize the normals\)$"):
            cornell_bake.query(p, np.float32([n]))
    n = np.float32([[0.3, 0.9, 0.1]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert cornell_bake.query(p, n).shape == (1, 3)


def test_a_cache_that_is_a_fifo_is_refused_at_once(cli, tmp_path):
    # Cache.load waited in open(2) for a writer, and Ctrl-C could not stop it.
    fifo = tmp_path / "c.vdb"
    os.mkfifo(fifo)
    script = textwrap.dedent("""
        import sys
        import vdb_bake
        try:
            vdb_bake.Cache.load(sys.argv[1])
        except vdb_bake.InputError as e:
            print(e)
    """)
    run = subprocess.run([sys.executable, "-c", script, str(fifo)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    message = str(fifo) + ": not a regular file (a device, FIFO or socket); .vdb files must be regular files"
    assert run.stdout.strip() == message
    assert cli_error(cli, "inspect", str(fifo)) == message


# Every function's leftover arguments are refused by name (pybind11 gave a many-line TypeError
# listing the C++ signature): a keyword it does not know, one too many by position, a required
# one missing; Scene() and Cache() say how they are made. (One given both by position and by
# name is still pybind11's TypeError: it refuses that call before vdb_bake sees it.)
def _calls(scene, cache):
    return {
        "Scene.load": (vdb_bake.Scene.load, ("x.json",)),
        "Scene.from_arrays": (vdb_bake.Scene.from_arrays, (V, T)),
        "Cache.load": (vdb_bake.Cache.load, ("x.vdb",)),
        "Cache.save": (cache.save, ("x.vdb",)),
        "Cache.query": (cache.query, (np.float32([[0, 0, 0]]), np.float32([[0, 0, 1]]))),
        "bake": (vdb_bake.bake, (scene,)),
        "render": (vdb_bake.render, (scene, cache)),
    }


ARG_COUNTS = {"Scene.load": 1, "Scene.from_arrays": 11, "Cache.load": 5, "Cache.save": 3,
              "Cache.query": 7, "bake": 15, "render": 18}


@pytest.mark.parametrize("name", sorted(ARG_COUNTS))
def test_an_unknown_keyword_is_refused_by_name(cornell_scene, cornell_bake, tmp_path, name):
    f, args = _calls(cornell_scene, cornell_bake)[name]
    with pytest.raises(vdb_bake.UsageError,
                       match=rf"^{name}\(\): no argument named 'photonz' \(its arguments: .*\)$"):
        f(*args, photonz=5)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", sorted(ARG_COUNTS))
def test_one_positional_argument_too_many_is_refused(cornell_scene, cornell_bake, name):
    f, args = _calls(cornell_scene, cornell_bake)[name]
    n = ARG_COUNTS[name]
    with pytest.raises(vdb_bake.UsageError,
                       match=rf"^{name}\(\): takes at most {n} positional arguments, got {n + 1}$"):
        f(*(list(args) + [None] * (n + 1 - len(args))))


@pytest.mark.parametrize("call, message", [
    (lambda: vdb_bake.bake(), r"^scene: a Scene is needed$"),
    (lambda: vdb_bake.render(), r"^scene: a Scene is needed$"),
    (lambda: vdb_bake.Scene.load(), r"^path: must be a path \(str, bytes or os.PathLike\), got NoneType$"),
    (lambda: vdb_bake.Cache.load(), r"^path: must be a path \(str, bytes or os.PathLike\), got NoneType$"),
    (lambda: vdb_bake.Scene(), r"^Scene\(\): a scene is made by Scene.load\(path\) or "
                               r"Scene.from_arrays\(vertices, triangles, ...\)$"),
    (lambda: vdb_bake.Scene("x.json"), r"^Scene\(\): a scene is made by"),
    (lambda: vdb_bake.Cache(), r"^Cache\(\): a cache is made by bake\(scene\) or Cache.load\(path\)$"),
])
def test_a_missing_argument_or_a_constructor_call_is_named(call, message):
    with pytest.raises(vdb_bake.UsageError, match=message):
        call()


def test_missing_arrays_and_query_points_are_named(cornell_bake):
    with pytest.raises(vdb_bake.UsageError, match=r"^vertices: "):
        vdb_bake.Scene.from_arrays()
    with pytest.raises(vdb_bake.UsageError, match=r"^points: "):
        cornell_bake.query()
