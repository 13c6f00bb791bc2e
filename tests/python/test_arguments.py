"""What issue #28's closing sweep of the module found: every argument of a wrong type, None or a
bool for a number is a vdb_bake.UsageError naming the argument (pybind11's typed parameters gave
a many-line TypeError, or took True as 1), and values the CLI cannot be given (a NUL in a path, a
voxel size of 0, an empty camera name, a cache that is a FIFO) are refused, not read as another
file or as the default."""
import json
import math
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
    (dict(photons=True), r"^photons: must be a whole number, got bool$"),
    (dict(photons=1.5), r"^photons: must be a whole number >= 1$"),
    (dict(photons=None), r"^photons: must be a whole number, got NoneType$"),
    (dict(photons=2**64), r"^photons: at most 2\^40 photons per bake$"),
    (dict(photons=-2**70), r"^photons: must be a whole number >= 1$"),
    (dict(seed=True), r"^seed: must be a whole number \(int\), got bool$"),
    (dict(max_depth=2**31), r"^max_depth: out of range$"),
    (dict(threads="2"), r"^threads: must be a whole number \(int\), got str$"),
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
    # A voxel size given is a value (unset is "from the resolution"): 0 is refused, by the
    # library's rule and text in both.
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(cornell_scene, photons=1000, voxel_size=0, output=str(tmp_path / "o.vdb"))
    assert str(e.value) == "voxel_size: must be a positive finite number"
    assert cli_error(cli, "bake", cornell_scene.source, "-o", str(tmp_path / "o.vdb"),
                     "--voxel-size", "0") == "voxel_size: must be a positive finite number"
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


# Every function binds its own arguments and refuses a bad call by name (pybind11 gave a
# many-line TypeError listing the C++ signature): a keyword it does not know, one too many by
# position, one given both by position and by name, a required one missing; Scene() and Cache()
# say how they are made.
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


ARG_COUNTS = {"Scene.load": 1, "Scene.from_arrays": 12, "Cache.load": 6, "Cache.save": 3,
              "Cache.query": 7, "bake": 17, "render": 20}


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


FIRST_ARGUMENT = {"Scene.load": "path", "Scene.from_arrays": "vertices", "Cache.load": "path",
                  "Cache.save": "path", "Cache.query": "points", "bake": "scene", "render": "scene"}


@pytest.mark.parametrize("name", sorted(ARG_COUNTS))
def test_an_argument_given_by_position_and_by_name_is_refused(cornell_scene, cornell_bake, tmp_path, name):
    f, args = _calls(cornell_scene, cornell_bake)[name]
    first = FIRST_ARGUMENT[name]
    with pytest.raises(vdb_bake.UsageError, match=rf"^{name}\(\): got '{first}' both by position and by name$"):
        f(*args, **{first: args[0]})
    assert not list(tmp_path.iterdir())


def test_a_keyword_that_is_no_text_is_named_by_its_repr(cornell_scene):
    # A lone surrogate has no UTF-8: the message shows its repr, not a UnicodeEncodeError.
    with pytest.raises(vdb_bake.UsageError, match=r"^bake\(\): no argument named ''\\udcff'' \(its arguments: "):
        vdb_bake.bake(cornell_scene, **{"\udcff": 1})
    with pytest.raises(vdb_bake.UsageError, match=r"^materials\[0\]: unknown key ''\\udcff'' \(known: "):
        vdb_bake.Scene.from_arrays(V, T, materials=[{"\udcff": 1}])


@pytest.mark.parametrize("name", sorted(ARG_COUNTS))
def test_the_docstring_starts_with_the_signature(cornell_scene, cornell_bake, name):
    f, _ = _calls(cornell_scene, cornell_bake)[name]
    short = name.split(".")[-1]
    self = "self, " if name in ("Cache.save", "Cache.query") else ""
    first_line = f.__doc__.splitlines()[0]
    assert first_line.startswith(f"{short}({self}{FIRST_ARGUMENT[name]}=None"), first_line
    assert first_line.count("=") == ARG_COUNTS[name], first_line


def test_a_call_binds_as_a_python_def_does(cornell_scene):
    # By position, by name in any order, and the defaults for the rest: the same bake each way.
    a = vdb_bake.bake(cornell_scene, 2000, 16, seed=3)
    b = vdb_bake.bake(seed=3, resolution=16, photons=2000, scene=cornell_scene)
    c = vdb_bake.bake(cornell_scene, 2000, 16, None, None, 100, 3)
    assert a.info == b.info == c.info
    assert a.info != vdb_bake.bake(cornell_scene, 2000, 16, seed=4).info  # the seed was bound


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


# Issue #28, session 17's sweep of the module: what Scene.from_arrays, bake and Cache.load took or
# refused unlike a JSON scene and the CLI.
PL = [{"position": (0.2, 0.2, 1), "power": (10, 10, 10)}]


def test_a_path_that_is_no_text_or_no_path_is_named(cornell_scene, tmp_path):
    class NoPath:
        def __fspath__(self):
            return 5

    with pytest.raises(vdb_bake.UsageError, match=r"^path: not valid text \(it holds a lone surrogate\)$"):
        vdb_bake.Scene.load("\ud800.json")
    with pytest.raises(vdb_bake.UsageError, match=r"^output: not valid text \(it holds a lone surrogate\)$"):
        vdb_bake.bake(cornell_scene, photons=100, resolution=4, output=str(tmp_path / "\ud800.vdb"))
    with pytest.raises(vdb_bake.UsageError, match=r"^path: must be a path \(str, bytes or os.PathLike\), "
                                                  r"got NoPath whose __fspath__\(\) gives no str or bytes$"):
        vdb_bake.Scene.load(NoPath())
    assert not list(tmp_path.iterdir())


def test_one_number_is_a_grey_colour_as_in_a_json_scene():
    grey = vdb_bake.Scene.from_arrays(
        V, T, materials=[{"albedo": 0.5, "emission": 2}], point_lights=[{"position": (0, 0, 1), "power": 10}],
        spot_lights=[{"position": (0, 0, 1), "direction": (0, 0, -1), "intensity": 3}],
        directional_lights=[{"direction": (0, 0, -1), "irradiance": 4}], environment=0.25)
    three = vdb_bake.Scene.from_arrays(
        V, T, materials=[{"albedo": (0.5,) * 3, "emission": (2,) * 3}],
        point_lights=[{"position": (0, 0, 1), "power": (10,) * 3}],
        spot_lights=[{"position": (0, 0, 1), "direction": (0, 0, -1), "intensity": (3,) * 3}],
        directional_lights=[{"direction": (0, 0, -1), "irradiance": (4,) * 3}], environment=(0.25,) * 3)
    assert grey.content_hash == three.content_hash
    with pytest.raises(vdb_bake.UsageError, match=r"^materials\[0\].albedo: must be in \[0, 1\], got 1.5$"):
        vdb_bake.Scene.from_arrays(V, T, materials=[{"albedo": 1.5}], point_lights=PL)


@pytest.mark.parametrize("kwargs, message", [
    (dict(point_lights=[{"power": 1}]), r"^point_lights\[0\]: needs 'position' and 'power'$"),
    (dict(point_lights=[{"position": (0, 0, 1)}]), r"^point_lights\[0\]: needs 'position' and 'power'$"),
    (dict(spot_lights=[{"position": (0, 0, 1), "intensity": 1}]),
     r"^spot_lights\[0\]: needs 'position', 'direction' and 'intensity'$"),
    (dict(directional_lights=[{"irradiance": (1, 1, 1)}]),
     r"^directional_lights\[0\]: needs 'direction' and 'irradiance'$"),
    (dict(cameras=[{}]), r"^cameras\[0\]: needs 'name', 'eye' and 'target'$"),
    (dict(cameras=[{"name": "a", "eye": (0, 0, 1)}]), r"^cameras\[0\]: needs 'name', 'eye' and 'target'$"),
    (dict(cameras=[{"name": "a", "eye": (0, 0, 1), "target": (0, 0, 0)},
                   {"name": "a", "eye": (0, 0, 2), "target": (0, 0, 0)}]),
     r"^cameras\[1\]: duplicate camera name 'a'$"),
    (dict(meters_per_unit=10 ** 400), r"^meters_per_unit: out of range \(beyond a double\)$"),
    # The JSON scene's text, as a bad argument (sweep 19: an InputError of another text).
    (dict(meters_per_unit=0), r"^meters_per_unit: must be in \[1e-06, 1e\+06\] \(micrometre to 1000 km units\)$"),
    (dict(meters_per_unit=2e6), r"^meters_per_unit: must be in \[1e-06, 1e\+06\] \(micrometre to 1000 km units\)$"),
])
def test_lights_and_cameras_need_what_a_json_scene_needs(kwargs, message):
    # Before, a missing key took a default silently: a sun with no direction baked a black cache.
    kwargs.setdefault("point_lights", PL)
    with pytest.raises(vdb_bake.UsageError, match=message):
        vdb_bake.Scene.from_arrays(V, T, **kwargs)


def test_a_list_for_a_one_column_array_names_its_shape():
    # Sweep 19: "material_indices: must be a numpy array (N, 0) of uint32".
    with pytest.raises(vdb_bake.UsageError, match=r"^material_indices: must be a numpy array \(N,\) of uint32$"):
        vdb_bake.Scene.from_arrays(V, T, material_indices=[0], point_lights=LIGHT)


def test_the_seed_radius_and_knn_are_taken_as_the_cli_takes_them(cli, cornell_scene, cornell_bake, tmp_path):
    small = dict(photons=500, resolution=8)
    assert vdb_bake.bake(cornell_scene, seed=2 ** 64 - 1, **small).info["seed"] == 2 ** 64 - 1
    with pytest.raises(vdb_bake.UsageError, match=r"^seed: '18446744073709551616' is out of range$"):
        vdb_bake.bake(cornell_scene, seed=2 ** 64, **small)
    with pytest.raises(vdb_bake.UsageError, match=r"^seed: must be a whole number >= 0$"):
        vdb_bake.render(cornell_scene, cornell_bake, seed=-1, width=4, height=4, spp=1)
    with pytest.raises(vdb_bake.UsageError, match=r"^radius: must be > 0$"):
        vdb_bake.bake(cornell_scene, radius=0.0, **small)
    assert cli_error(cli, "bake", cornell_scene.source, "-o", str(tmp_path / "r.vdb"), "--radius", "0") == \
        "radius: must be > 0"
    octree = str(tmp_path / "o.vdb")
    cornell_bake.save(octree)
    with pytest.raises(vdb_bake.UsageError, match=r"^knn: applies to the kd-tree backends, not octree \("):
        vdb_bake.Cache.load(octree, knn=5)
    with pytest.raises(vdb_bake.UsageError, match=r"^knn: must be in \[1, 100000\]$"):
        vdb_bake.Cache.load(octree, knn=-1)
    assert vdb_bake.Cache.load(octree).info["photons"] == cornell_bake.info["photons"]


def test_spot_cone_angles_take_what_a_json_scene_takes(tmp_path):
    # The JSON scene checks its degrees in double; Python checked the radians after the rounding
    # to float, so 90.0000001 degrees passed as pi/2.
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for degrees, accepted in ((90.0, True), (90.0000001, False), (45.0, True), (-1e-300, False)):
        spot = {"position": (0, 0, 1), "direction": (0, 0, -1), "intensity": 1,
                "inner_angle": 0.0, "outer_angle": math.radians(degrees)}
        doc = {"meshes": [{"file": "t.obj"}], "spot_lights": [
            {"position": [0, 0, 1], "direction": [0, 0, -1], "intensity": 1, "inner_angle_deg": 0,
             "outer_angle_deg": degrees}]}
        (tmp_path / "s.json").write_text(json.dumps(doc))
        if accepted:
            vdb_bake.Scene.from_arrays(V, T, spot_lights=[spot])
            vdb_bake.Scene.load(str(tmp_path / "s.json"))
            continue
        with pytest.raises(vdb_bake.UsageError,
                           match=r"^spot_lights\[0\]\.outer_angle: must be in \[0, pi/2\] radians, got "):
            vdb_bake.Scene.from_arrays(V, T, spot_lights=[spot])
        with pytest.raises(vdb_bake.InputError, match=r"outer_angle_deg: must be in \[0, 90\] degrees$"):
            vdb_bake.Scene.load(str(tmp_path / "s.json"))


def test_a_numpy_bool_or_array_is_no_whole_number(cornell_scene, cornell_bake):
    """numpy.bool_ has __index__ (photons=numpy.bool_(True) baked 1 photon, width=numpy.bool_(True)
    rendered 1 pixel wide) and a one-element array's __index__ raises ("out of range" was said):
    both are refused by their type, as True is; numpy's integer scalars are whole numbers."""
    for value, name in ((np.bool_(True), "bool_?"), (np.array([2000]), "ndarray"), (True, "bool"),
                        (np.float64(2000), "float64")):
        if name != "float64":  # photons takes a whole float, as --photons takes 2e3
            with pytest.raises(vdb_bake.UsageError, match=r"^photons: must be a whole number, got %s$" % name):
                vdb_bake.bake(cornell_scene, photons=value, resolution=8)
        with pytest.raises(vdb_bake.UsageError, match=r"^width: must be a whole number \(int\), got %s$" % name):
            vdb_bake.render(cornell_scene, cornell_bake, **{**VIEW, "width": value})
    with pytest.raises(vdb_bake.UsageError, match=r"^meters_per_unit: must be a number, got bool_?$"):
        vdb_bake.Scene.from_arrays(V, T, point_lights=LIGHT, meters_per_unit=np.bool_(True))
    assert vdb_bake.bake(cornell_scene, photons=np.int64(1000), resolution=8).info["photons"] == 1000


def test_a_spot_blend_gives_blenders_edge():
    spot = {"position": (0, 0, 1), "direction": (0, 0, -1), "intensity": 1, "outer_angle": 0.6}
    gltf_edge = vdb_bake.Scene.from_arrays(V, T, spot_lights=[spot])
    blender_edge = vdb_bake.Scene.from_arrays(V, T, spot_lights=[dict(spot, blend=0.3)])
    assert blender_edge.content_hash != gltf_edge.content_hash
    with pytest.raises(vdb_bake.UsageError,
                       match=r"^spot_lights\[0\]\.blend: must be in \[0, 1\] \(Blender's spot blend\), got 1.5$"):
        vdb_bake.Scene.from_arrays(V, T, spot_lights=[dict(spot, blend=1.5)])
    with pytest.raises(vdb_bake.UsageError,
                       match=r"^spot_lights\[0\]: give inner_angle \(glTF's edge\) or blend \(Blender's\), not both$"):
        vdb_bake.Scene.from_arrays(V, T, spot_lights=[dict(spot, blend=0.3, inner_angle=0.1)])


def test_area_lights_are_a_json_scenes(tmp_path):
    # Scene.from_arrays' area_lights are a JSON scene's area_lights: the same lights hash the
    # same (a cache baked from one serves the other), and the rules are the same.
    lights = [
        {"name": "key", "position": (0.2, 0.3, 1), "direction": (0, 0, -1), "x_axis": (1, 0, 0),
         "shape": "rectangle", "size": 0.5, "size_y": 0.25, "power": (10, 20, 30)},
        {"position": (0.1, 0.1, 2), "direction": (0, 0, -1), "shape": "disk", "size": 0.4, "power": 5},
    ]
    grey = {"albedo": (0.5, 0.5, 0.5)}  # the same material in both (an OBJ alone gets MTL defaults)
    arrays = vdb_bake.Scene.from_arrays(V, T, materials=[grey], area_lights=lights)
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.json").write_text(json.dumps({"meshes": [{"file": "t.obj", "material": grey}],
                                                 "area_lights": lights}))
    assert arrays.content_hash == vdb_bake.Scene.load(tmp_path / "s.json").content_hash
    assert arrays.content_hash != vdb_bake.Scene.from_arrays(V, T, materials=[grey],
                                                             area_lights=lights[:1]).content_hash
    square = {"position": (0, 0, 1), "direction": (0, 0, -1), "size": 1, "power": 1}
    with pytest.raises(vdb_bake.UsageError, match=r"^area_lights\[0\]: a square needs 'x_axis' "
                       r"\(the direction of its local X, perpendicular to 'direction'\)$"):
        vdb_bake.Scene.from_arrays(V, T, area_lights=[square])
    with pytest.raises(vdb_bake.UsageError, match=r"^area_lights\[0\]\.shape: must be 'square', "
                       r"'rectangle', 'disk' or 'ellipse' \(got 'star'\)$"):
        vdb_bake.Scene.from_arrays(V, T, area_lights=[dict(square, shape="star", x_axis=(1, 0, 0))])
    with pytest.raises(vdb_bake.UsageError, match=r"^area_lights\[0\]: an ellipse needs 'size_y'$"):
        vdb_bake.Scene.from_arrays(V, T, area_lights=[dict(square, shape="ellipse", x_axis=(1, 0, 0))])
    with pytest.raises(vdb_bake.UsageError, match=r"^area_lights\[0\]: unknown key 'spread'"):
        vdb_bake.Scene.from_arrays(V, T, area_lights=[dict(square, x_axis=(1, 0, 0), spread=1.0)])
    with pytest.raises(vdb_bake.InputError, match=r"area light 0: x axis must be a non-zero vector "
                       r"perpendicular to the direction$"):
        vdb_bake.Scene.from_arrays(V, T, area_lights=[dict(square, x_axis=(0, 0, 1))])


def test_a_sun_angle_is_blenders():
    sun = {"direction": (0, 0, -1), "irradiance": 3}
    parallel = vdb_bake.Scene.from_arrays(V, T, directional_lights=[sun])
    assert vdb_bake.Scene.from_arrays(V, T, directional_lights=[dict(sun, angle=0.2)]).content_hash != \
        parallel.content_hash
    with pytest.raises(vdb_bake.UsageError, match=r"^directional_lights\[0\]\.angle: must be in \[0, pi\] "
                       r"radians \(the sun's angular diameter\), got 4"):
        vdb_bake.Scene.from_arrays(V, T, directional_lights=[dict(sun, angle=4)])


def test_a_light_radius_is_blenders(tmp_path):
    # point and spot lights take Blender's radius and soft falloff as a JSON scene's do.
    grey = {"albedo": (0.5, 0.5, 0.5)}
    bulb = {"position": (0, 0, 1), "power": 5}
    spot = {"position": (0, 0, 2), "direction": (0, 0, -1), "intensity": 1}
    plain = vdb_bake.Scene.from_arrays(V, T, materials=[grey], point_lights=[bulb], spot_lights=[spot])
    round_ = vdb_bake.Scene.from_arrays(V, T, materials=[grey],
                                        point_lights=[dict(bulb, radius=0.25, soft_falloff=False)],
                                        spot_lights=[dict(spot, radius=0.1)])
    assert plain.content_hash != round_.content_hash
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.json").write_text(json.dumps({
        "meshes": [{"file": "t.obj", "material": grey}],
        "point_lights": [dict(bulb, radius=0.25, soft_falloff=False)],
        "spot_lights": [dict(spot, radius=0.1)]}))
    assert vdb_bake.Scene.load(tmp_path / "s.json").content_hash == round_.content_hash
    with pytest.raises(vdb_bake.UsageError, match=r"^point_lights\[0\]\.radius: must be in \[0, 1e11\] "
                       r"world units, got -1"):
        vdb_bake.Scene.from_arrays(V, T, point_lights=[dict(bulb, radius=-1)])
    with pytest.raises(vdb_bake.UsageError, match=r"^spot_lights\[0\]\.soft_falloff: must be True or False, "
                       r"got int$"):
        vdb_bake.Scene.from_arrays(V, T, spot_lights=[dict(spot, soft_falloff=1)])
