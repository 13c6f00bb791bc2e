"""The Python module goes through the pipeline's rules, as the CLI does (issue #28): options that
do not apply are refused by the same message, outputs never replace inputs, a raising progress
callable leaves no file, bad query values are refused, text that is not UTF-8 still reads, and
a wrong argument type names the argument."""
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import vdb_bake
from conftest import CORNELL, as_text, cli_error


@pytest.fixture(scope="module")
def cornell_file(tmp_path_factory):
    """The Cornell bake written to a file (a cache for `render --cache`)."""
    path = tmp_path_factory.mktemp("cache") / "c.vdb"
    vdb_bake.bake(vdb_bake.Scene.load(str(CORNELL)), photons=20000, resolution=32, output=str(path))
    return str(path)


def small_view(**kw):
    return dict(width=8, height=8, spp=1, **kw)


# ---- options that do not apply: refused by the CLI's message ----

@pytest.mark.parametrize("kwargs, flags, message", [
    (dict(mode="direct", gather_rays=8), ["--mode", "direct", "--gather-rays", "8"],
     "gather_rays: applies to gather mode only, not direct"),
    (dict(mode="direct", light_samples=2), ["--mode", "direct", "--light-samples", "2"],
     "light_samples: applies to gather mode only, not direct"),
    (dict(path_depth=3), ["--path-depth", "3"], "path_depth: applies to path mode only, not gather"),
])
def test_render_options_of_another_mode_are_refused(cli, cornell_scene, cornell_file, tmp_path, kwargs,
                                                     flags, message):
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, vdb_bake.Cache.load(cornell_file, cornell_scene), **small_view(**kwargs))
    assert str(e.value) == message
    out = str(tmp_path / "o.png")
    assert cli_error(cli, "render", cornell_scene.source, "--cache", cornell_file, "-o", out, *flags) == message
    assert not list(tmp_path.iterdir())


def test_gather_options_in_path_mode_are_refused(cli, cornell_scene, tmp_path):
    message = "light_samples: applies to gather mode only, not path (a path samples one light per vertex)"
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, mode="path", light_samples=2, **small_view())
    assert str(e.value) == message
    assert cli_error(cli, "render", cornell_scene.source, "--mode", "path", "--light-samples", "2",
                     "-o", str(tmp_path / "o.png")) == message
    with pytest.raises(vdb_bake.UsageError, match=r"^gather_rays: applies to gather mode only, not path$"):
        vdb_bake.render(cornell_scene, mode="path", gather_rays=2, **small_view())
    # Given in their own mode they are used.
    assert vdb_bake.render(cornell_scene, mode="path", path_depth=2, **small_view()).shape == (8, 8, 3)


def test_half_without_an_exr_output_is_refused(cli, cornell_scene, cornell_file, tmp_path):
    cache = vdb_bake.Cache.load(cornell_file, cornell_scene)
    png = str(tmp_path / "o.png")
    message = "half: applies to .exr outputs only, and none is given"
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, cache, output=png, half=True, **small_view())
    assert str(e.value) == message
    assert cli_error(cli, "render", cornell_scene.source, "--cache", cornell_file, "-o", png, "--half") == message
    with pytest.raises(vdb_bake.UsageError, match="^half: applies to .exr outputs only"):
        vdb_bake.render(cornell_scene, cache, half=True, **small_view())  # no output at all
    assert not list(tmp_path.iterdir())
    vdb_bake.render(cornell_scene, cache, output=[png, str(tmp_path / "o.exr")], half=True, **small_view())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.exr", "o.png"]


def test_bake_file_options_without_an_output_are_refused(cornell_scene):
    message = "grid_style/half: apply to the written cache, and no output (output) is given"
    for kwargs in (dict(half=True), dict(grid_style="houdini"), dict(grid_style="blender")):
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.bake(cornell_scene, photons=1000, resolution=8, **kwargs)
        assert str(e.value) == message, kwargs
    # half=False asks for nothing (as a left-out --half): accepted, as render's half=False is.
    vdb_bake.bake(cornell_scene, photons=1000, resolution=8, half=False)


def test_an_empty_output_is_refused(cornell_scene, tmp_path):
    for call in (lambda: vdb_bake.bake(cornell_scene, photons=1000, resolution=8, output=""),
                 lambda: vdb_bake.bake(cornell_scene, photons=1000, resolution=8, stats=""),
                 lambda: vdb_bake.render(cornell_scene, mode="path", output="", **small_view()),
                 lambda: vdb_bake.render(cornell_scene, mode="path", output=[str(tmp_path / "a.png"), ""],
                                         **small_view())):
        with pytest.raises(vdb_bake.UsageError, match=r"^(output|stats|output\[1\]): must not be empty \(a file path\)$"):
            call()
    with pytest.raises(vdb_bake.UsageError, match=r"^output: must be a path \(str, bytes or os.PathLike\), got int$"):
        vdb_bake.bake(cornell_scene, photons=1000, resolution=8, output=3)
    assert not list(tmp_path.iterdir())


def test_resolution_and_voxel_size_together_are_refused(cornell_scene):
    with pytest.raises(vdb_bake.UsageError, match="^voxel_size excludes resolution"):
        vdb_bake.bake(cornell_scene, photons=1000, resolution=8, voxel_size=0.1)


def test_a_radius_under_half_a_voxel_is_refused_as_by_the_cli(cli, cornell_scene, tmp_path):
    # Through photons' checkRadius, as `bake --radius`: the kernel would be under one voxel.
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(cornell_scene, photons=1000, resolution=16, radius=5.0)
    assert str(e.value).startswith("radius 5: narrower than half a voxel ("), str(e.value)
    assert str(e.value) == cli_error(cli, "bake", str(CORNELL), "-o", str(tmp_path / "c.vdb"),
                                     "--resolution", "16", "--photons", "1000", "--radius", "5")
    assert not list(tmp_path.iterdir())


def test_the_same_output_twice_is_refused(cornell_scene, tmp_path):
    # Through the pipeline's checkDistinctOutputs, as `render -o a.png -o ./a.png`.
    a = str(tmp_path / "a.png")
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, mode="path", output=[a, a], **small_view())
    assert str(e.value).startswith("output: " + a + " is also the file given to output"), str(e.value)
    assert not list(tmp_path.iterdir())


def test_a_cache_is_refused_in_path_mode(cli, cornell_scene, cornell_file, tmp_path):
    message = "cache: path mode does not read a cache"
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.render(cornell_scene, vdb_bake.Cache.load(cornell_file, cornell_scene), mode="path", **small_view())
    assert str(e.value) == message
    assert cli_error(cli, "render", cornell_scene.source, "--cache", cornell_file, "--mode", "path",
                     "-o", str(tmp_path / "o.png")) == message


def test_an_unlit_cache_is_refused(cli, cornell_scene, tmp_path):
    unlit = str(tmp_path / "unlit.vdb")
    run = subprocess.run([cli, "voxelize", cornell_scene.source, "-o", unlit, "--resolution", "16", "--quiet"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    message = unlit + ": an unlit cache (voxelized, no photons traced); bake it with `vdb_bake bake`"
    assert cli_error(cli, "render", cornell_scene.source, "--cache", unlit, "-o", str(tmp_path / "o.png")) == message
    for scene in (cornell_scene, None):
        cache = vdb_bake.Cache.load(unlit, scene)
        with pytest.raises(vdb_bake.InputError) as e:
            vdb_bake.render(cornell_scene, cache, output=str(tmp_path / "o.png"), **small_view())
        assert str(e.value) == message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["unlit.vdb"]


def test_without_a_cache_the_in_memory_bake_uses_the_renders_seed():
    # As `vdb_bake render --seed 5` (one seed for the bake and the render): a floor under a
    # light, cheap to bake with the default 1e6 photons.
    v = np.float32([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    scene = vdb_bake.Scene.from_arrays(v, np.uint32([[0, 2, 1], [0, 3, 2]]),
                                       point_lights=[{"position": (0.2, 1, 0.1), "power": (10, 10, 10)}])
    # Direct mode shows the cache itself (gather rays from a lone floor would hit nothing).
    view = dict(camera={"eye": (0, 2, 2), "target": (0, 0, 0)}, mode="direct", width=12, height=12, spp=4,
                seed=5)
    in_memory = vdb_bake.render(scene, **view)
    assert np.array_equal(in_memory, vdb_bake.render(scene, vdb_bake.bake(scene, seed=5), **view))
    assert not np.array_equal(in_memory, vdb_bake.render(scene, vdb_bake.bake(scene, seed=1), **view))


# ---- outputs over inputs: Cache.save ----

@pytest.fixture
def scene_copy(tmp_path):
    d = tmp_path / "scene"
    shutil.copytree(CORNELL.parent, d)
    return d


def test_save_refuses_the_scenes_own_files(scene_copy):
    scene = vdb_bake.Scene.load(str(scene_copy / "cornell.json"))
    cache = vdb_bake.bake(scene, photons=2000, resolution=16)
    before = {p.name: p.read_bytes() for p in scene_copy.iterdir()}
    for name, what in (("cornell_box.obj", "a mesh file of the scene"), ("cornell.json", "the scene file")):
        path = str(scene_copy / name)
        with pytest.raises(vdb_bake.UsageError) as e:
            cache.save(path)
        assert str(e.value) == "save: " + path + " is also " + what
    assert {p.name: p.read_bytes() for p in scene_copy.iterdir()} == before


def test_save_refuses_a_path_not_ending_in_vdb(cornell_bake, tmp_path):
    path = str(tmp_path / "cache.png")
    with pytest.raises(vdb_bake.UsageError) as e:
        cornell_bake.save(path)
    assert str(e.value).startswith("save: " + path + " must end in .vdb (a cache file")
    assert not list(tmp_path.iterdir())
    cornell_bake.save(str(tmp_path / "cache.VDB"))  # any letter case, as `bake -o`


def test_a_loaded_cache_is_not_saved_over_its_file(cornell_bake, cornell_scene, tmp_path):
    path = str(tmp_path / "c.vdb")
    cornell_bake.save(path)
    before = open(path, "rb").read()
    for scene in (None, cornell_scene):
        loaded = vdb_bake.Cache.load(path, scene)
        with pytest.raises(vdb_bake.UsageError) as e:
            loaded.save(path)
        assert str(e.value).startswith("save: " + path + " is also the file this bake was read from")
        assert "color and emission grids" in str(e.value)
    assert open(path, "rb").read() == before
    # Elsewhere it is written (without the display grids, as documented).
    vdb_bake.Cache.load(path).save(str(tmp_path / "copy.vdb"))
    assert (tmp_path / "copy.vdb").is_file()


# ---- a progress callable that raises: no output ----

def events_of(call):
    seen = []
    call(lambda stage, done, total: seen.append((stage, done, total)))
    return seen


def raise_at(last):
    def progress(stage, done, total):
        if (stage, done, total) == last:
            raise RuntimeError("stop at " + stage)
    return progress


@pytest.mark.parametrize("job", ["bake", "render"])
def test_an_exception_of_progress_on_its_last_report_leaves_no_file(cornell_scene, tmp_path, job):
    def run(out, progress):
        if job == "bake":
            vdb_bake.bake(cornell_scene, photons=2000, resolution=16, output=str(out), progress=progress)
        else:
            vdb_bake.render(cornell_scene, mode="path", output=str(out), progress=progress, **small_view())
    ext = ".vdb" if job == "bake" else ".png"
    seen = events_of(lambda p: run(tmp_path / ("first" + ext), p))
    assert seen and (tmp_path / ("first" + ext)).is_file()
    last = seen[-1]
    for i in range(5):  # the race the commit waited for lost every time (render 10 of 10)
        out = tmp_path / (f"out{i}" + ext)
        with pytest.raises(RuntimeError, match="^stop at "):
            run(out, raise_at(last))
        assert sorted(p.name for p in tmp_path.iterdir()) == ["first" + ext], f"try {i}: {last}"


# ---- Cache.query values ----

@pytest.mark.parametrize("column, value, message", [
    ("points", np.nan, r"^points\[1\]: \(nan, 0.5, 0.5\) is not finite$"),
    ("points", np.inf, r"^points\[1\]: \(inf, 0.5, 0.5\) is not finite$"),
    ("normals", np.nan, r"^normals\[1\]: \(nan, 1, 0\) is not finite$"),
    ("normals", 0.0, r"^normals\[1\]: \(0, 0, 0\) has no direction \(a unit normal is needed\)$"),
])
def test_query_refuses_points_and_normals_without_an_answer(cornell_bake, column, value, message):
    p = np.full((3, 3), 0.5, np.float32)
    n = np.float32([[0, 1, 0]] * 3)
    if column == "points":
        p[1, 0] = value
    elif value == 0.0:
        n[1] = 0.0
    else:
        n[1, 0] = value
    out = np.full((3, 3), -7.0, np.float32)
    with pytest.raises(vdb_bake.UsageError, match=message):
        cornell_bake.query(p, n, out=out)
    assert (out == -7.0).all()  # nothing written


@pytest.mark.parametrize("footprint, shown", [(np.nan, "nan"), (-0.5, "-0.5"), (np.inf, "inf")])
def test_query_refuses_a_footprint_that_is_not_a_width(cornell_bake, footprint, shown):
    p = np.full((2, 3), 0.5, np.float32)
    n = np.float32([[0, 1, 0]] * 2)
    f = np.float32([0.1, footprint])
    with pytest.raises(vdb_bake.UsageError,
                       match=rf"^footprints\[1\]: {shown} is not a width \(a finite number >= 0 of world units\)$"):
        cornell_bake.query(p, n, filter="mip", footprints=f)
    assert cornell_bake.query(p, n, filter="mip", footprints=np.float32([0.1, 0.0])).shape == (2, 3)


# ---- text that is not UTF-8 ----

def test_a_latin1_file_name_gives_a_message(cli, tmp_path):
    name = os.fsencode(str(tmp_path)) + b"/caf\xe9.json"
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(name)
    assert str(e.value) == str(tmp_path) + "/caf\u00e9.json: no such file"  # not empty
    assert str(e.value) == cli_error(cli, "bake", name, "-o", str(tmp_path / "o.vdb"))


def test_latin1_metadata_reads(tmp_path):
    d = os.fsencode(str(tmp_path))
    for f in CORNELL.parent.iterdir():
        shutil.copy(f, tmp_path)
    latin1 = d + b"/caf\xe9.json"
    os.rename(d + b"/cornell.json", latin1)
    scene = vdb_bake.Scene.load(latin1)
    assert os.fsencode(scene.source) == latin1  # os.fsdecode's spelling: opens the same file
    cache = vdb_bake.bake(scene, photons=2000, resolution=16, output=d + b"/b\xe9.vdb")
    assert cache.info["scene_file"] == as_text(latin1)  # no UnicodeDecodeError
    assert cache.stats["scene"] == as_text(latin1)
    loaded = vdb_bake.Cache.load(d + b"/b\xe9.vdb")
    assert loaded.info["scene_file"] == as_text(latin1)
    assert "caf\u00e9.json" in repr(scene)
    with pytest.raises(vdb_bake.InputError) as e:  # a message naming the file is not empty
        other = vdb_bake.Scene.from_arrays(np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.uint32([[0, 1, 2]]),
                                           point_lights=[{"position": (0, 0, 1), "power": (1, 1, 1)}])
        vdb_bake.Cache.load(d + b"/b\xe9.vdb", other)
    assert str(e.value).startswith(as_text(d + b"/b\xe9.vdb") + ": cache was baked from a different scene")


# ---- argument types ----

def test_from_arrays_names_the_argument_of_a_wrong_type():
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    t = np.uint32([[0, 1, 2]])
    light = [{"position": (0, 0, 1), "power": (1, 1, 1)}]
    cases = [
        (dict(name=5), r"^name: must be a str, got int$"),
        (dict(meters_per_unit="1"), r"^meters_per_unit: must be a number, got str$"),
        (dict(materials=[{"name": 3}]), r"^materials\[0\].name: must be a str, got int$"),
        (dict(point_lights=[{"name": b"L", "power": (1, 1, 1)}]), r"^point_lights\[0\].name: must be a str, got bytes$"),
        (dict(spot_lights=[{"inner_angle": "0.1"}]), r"^spot_lights\[0\].inner_angle: must be a number, got str$"),
        (dict(spot_lights=[{"outer_angle": None}]), r"^spot_lights\[0\].outer_angle: must be a number, got NoneType$"),
        (dict(cameras=[{"fov": [40]}]), r"^cameras\[0\].fov: must be a number, got list$"),
    ]
    for kwargs, message in cases:
        kwargs.setdefault("point_lights", light)
        with pytest.raises(vdb_bake.UsageError, match=message):
            vdb_bake.Scene.from_arrays(v, t, **kwargs)
    # Numbers of numpy types are numbers.
    spot = {"position": (0, 0, 1), "direction": (0, 0, -1), "intensity": 1, "inner_angle": np.float32(0.1)}
    vdb_bake.Scene.from_arrays(v, t, point_lights=light, spot_lights=[spot],
                               meters_per_unit=np.float64(0.01))


def test_a_camera_of_a_wrong_type_is_named(cornell_scene):
    with pytest.raises(vdb_bake.UsageError, match=r"^camera: must be None, a camera name \(str\) or a dict, got int$"):
        vdb_bake.render(cornell_scene, camera=3, mode="path", **small_view())
    with pytest.raises(vdb_bake.UsageError, match=r"^camera.fov: must be a number, got str$"):
        vdb_bake.render(cornell_scene, camera={"eye": (0, 1, 3), "target": (0, 1, 0), "fov": "40"}, mode="path",
                        **small_view())


# ---- a FIFO scene with no writer ----

def test_ctrl_c_stops_scene_load_of_a_fifo_without_a_writer(tmp_path):
    fifo = tmp_path / "scene.json"
    os.mkfifo(fifo)
    script = textwrap.dedent("""
        import os, signal, sys, threading, time
        import vdb_bake
        threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        t0 = time.monotonic()
        try:
            vdb_bake.Scene.load(sys.argv[1])
        except KeyboardInterrupt:
            print(f"interrupted after {time.monotonic() - t0:.2f} s")
            sys.exit(0)
        sys.exit(3)
    """)
    run = subprocess.run([sys.executable, "-c", script, str(fifo)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    print(run.stdout.strip())
    assert float(run.stdout.split()[2]) < 5.0


def test_a_whole_number_option_of_a_wrong_type_is_named(cornell_scene):
    with pytest.raises(vdb_bake.UsageError, match=r"^resolution: must be a whole number \(int\), got float$"):
        vdb_bake.bake(cornell_scene, photons=1000, resolution=16.0)
    with pytest.raises(vdb_bake.UsageError, match=r"^path_depth: must be a whole number \(int\), got str$"):
        vdb_bake.render(cornell_scene, mode="path", path_depth="3", **small_view())
    assert vdb_bake.bake(cornell_scene, photons=1000, resolution=np.int64(8)).info["resolution"] == 8


def test_memory_limit_is_the_clis(cli, cornell_scene, tmp_path):
    """memory_limit takes what --memory-limit takes and refuses what it refuses; a job over it is
    refused before it allocates with the CLI's message, as the base vdb_bake.Error (exit 1 in the
    CLI), and writes nothing. (The module had no memory limit at all before session 18.)"""
    import re
    out = str(tmp_path / "c.vdb")
    with pytest.raises(vdb_bake.Error) as e:
        vdb_bake.bake(cornell_scene, resolution=2048, memory_limit="1.5G", output=out)
    assert type(e.value) is vdb_bake.Error, type(e.value)
    said = cli_error(cli, "bake", str(CORNELL), "-o", out, "--resolution", "2048", "--memory-limit", "1.5G")
    # The estimate is measured from the process's RSS, which differs between the two processes.
    number = r"[0-9.]+ [KMG]iB"
    assert re.sub(number, "N", str(e.value)) == re.sub(number, "N", said), (str(e.value), said)
    assert str(e.value).startswith("memory_limit: estimated peak memory ")
    assert str(e.value).endswith(" exceeds the limit of 1.50 GiB; nothing was done"), str(e.value)
    with pytest.raises(vdb_bake.Error, match=r"exceeds the limit of 1\.00 MiB; nothing was done$"):
        vdb_bake.render(cornell_scene, mode="path", width=64, height=64, spp=1, memory_limit=2**20)
    with pytest.raises(vdb_bake.Error, match=r"exceeds the limit of 1\.00 MiB; nothing was done$"):
        vdb_bake.Cache.load(_small_cache(cornell_scene, tmp_path), memory_limit="1M")
    # The sizes --memory-limit refuses, refused with its message (the argument's name for the flag's).
    for bad in ("0", "-1G", "4X", "", "nan", str(2**61)):
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.bake(cornell_scene, photons=1000, resolution=8, memory_limit=bad)
        flag = cli_error(cli, "bake", str(CORNELL), "-o", out, "--memory-limit", bad)
        assert str(e.value) == flag.replace("memory_limit: ", "memory_limit: ", 1), (bad, str(e.value), flag)
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.bake(cornell_scene, photons=1000, resolution=8, memory_limit=0)  # as "0"
    assert str(e.value).startswith("memory_limit: must be at least 1 byte, got '0'"), str(e.value)
    for bad in (True, 1.5e9, [4]):
        with pytest.raises(vdb_bake.UsageError, match=r"^memory_limit: must be None, a size such as '4G' or a whole "
                                                      r"number of bytes, got (bool|float|list)$"):
            vdb_bake.bake(cornell_scene, photons=1000, resolution=8, memory_limit=bad)
    assert not (tmp_path / "c.vdb").exists()
    # A limit the bake fits in: accepted, in bytes or as text.
    vdb_bake.bake(cornell_scene, photons=1000, resolution=8, memory_limit=8 * 2**30)
    vdb_bake.bake(cornell_scene, photons=1000, resolution=8, memory_limit="8G")


def _peak_rss_since_reset():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM:"))


def test_an_in_memory_cache_renders_under_its_memory_limit(cornell_scene):
    """render(scene, cache) with a cache in memory counts the query table the render builds
    (32 bytes per cluster), as `render --cache FILE` does: session 18's sweep went ~4 MiB over a
    limit just above the estimate, which counted the image and the BVH only. Measured here: the
    process's peak RSS (reset through /proc/self/clear_refs) stays under a limit 1 % above the
    estimate the refusal of a 1 MiB limit reports (one process: the RSS the estimate starts from
    moves by less than that between the two calls)."""
    import re
    cache = vdb_bake.bake(cornell_scene, photons=20000, resolution=320)
    view = dict(width=32, height=32, spp=1, gather_rays=1)
    with pytest.raises(vdb_bake.Error) as e:
        vdb_bake.render(cornell_scene, cache, memory_limit="1M", **view)
    units = {"KiB": 2**10, "MiB": 2**20, "GiB": 2**30}
    tables = re.search(r"query tables ([0-9.]+) (KiB|MiB|GiB)", str(e.value))
    assert tables, str(e.value)
    assert float(tables.group(1)) * units[tables.group(2)] >= 0.99 * 32 * cache.info["clusters"], str(e.value)
    estimate = re.match(r"memory_limit: estimated peak memory ([0-9.]+) (KiB|MiB|GiB) ", str(e.value))
    assert estimate, str(e.value)
    limit = int(float(estimate.group(1)) * units[estimate.group(2)] * 1.01)
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # the peak RSS starts again from the RSS now
    vdb_bake.render(cornell_scene, cache, memory_limit=limit, **view)
    peak = _peak_rss_since_reset()
    assert peak < limit, (peak / 2**20, limit / 2**20, str(e.value))


def test_a_first_render_imports_numpy_before_its_memory_check(tmp_path):
    """render() returns a numpy array; a process that had not imported numpy imported it after the
    memory check (~20 MiB past a limit just above the estimate, session 18's sweep). In a fresh
    process: the estimate a 1 MiB limit's refusal reports, then a render under a limit 1 % above
    it, whose peak RSS (reset through /proc/self/clear_refs) stays under that limit."""
    import subprocess, sys
    script = r"""
import re, sys
import vdb_bake
assert "numpy" not in sys.modules
scene = vdb_bake.Scene.load(sys.argv[1])
view = dict(mode="path", path_depth=2, width=32, height=32, spp=1)
try:
    vdb_bake.render(scene, memory_limit="1M", **view)
    raise SystemExit("not refused")
except vdb_bake.Error as e:
    m = re.match(r"memory_limit: estimated peak memory ([0-9.]+) (KiB|MiB|GiB) ", str(e))
    estimate = float(m.group(1)) * {"KiB": 2**10, "MiB": 2**20, "GiB": 2**30}[m.group(2)]
limit = int(estimate * 1.01)
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")
vdb_bake.render(scene, memory_limit=limit, **view)
with open("/proc/self/status") as f:
    peak = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM:"))
print(peak, limit)
"""
    run = subprocess.run([sys.executable, "-c", script, str(CORNELL)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    peak, limit = map(int, run.stdout.split())
    assert peak < limit, (peak / 2**20, limit / 2**20)


def _small_cache(scene, tmp_path):
    path = str(tmp_path / "small.vdb")
    vdb_bake.bake(scene, photons=1000, resolution=8, output=path)
    return path
