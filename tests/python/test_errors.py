"""Errors reach Python as vdb_bake.Error subclasses carrying the one-line message the CLI prints
after "vdb_bake: error: " (checked against the CLI itself for the same input)."""
import json
import re
import subprocess
import warnings

import numpy as np
import pytest

import vdb_bake
from conftest import cli_error


def test_missing_scene_is_the_cli_message(cli, tmp_path):
    missing = str(tmp_path / "nope.json")
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(missing)
    assert str(e.value) == cli_error(cli, "bake", missing, "-o", str(tmp_path / "o.vdb"))
    assert str(e.value) == missing + ": no such file"
    assert isinstance(e.value, vdb_bake.Error) and isinstance(e.value, RuntimeError)


@pytest.mark.parametrize("kwargs, flags, error", [
    (dict(resolution=1), ["--resolution", "1"], vdb_bake.UsageError),
    (dict(threads=-1), ["--threads", "-1"], vdb_bake.UsageError),
    (dict(max_depth=0), ["--max-depth", "0"], vdb_bake.UsageError),
    (dict(resolution=16, mip_levels=99), ["--resolution", "16", "--mip-levels", "99"], vdb_bake.UsageError),
    (dict(stats="/dev/null/x.json"), ["--stats", "/dev/null/x.json"], vdb_bake.InputError),
])
def test_bad_options_are_errors_with_the_cli_message(cli, cornell_scene, tmp_path, kwargs, flags, error):
    out = str(tmp_path / "o.vdb")
    with pytest.raises(error) as e:
        vdb_bake.bake(cornell_scene, photons=1000, output=out, **kwargs)
    assert str(e.value) == cli_error(cli, "bake", cornell_scene.source, "-o", out, "--photons", "1000", *flags)
    assert isinstance(e.value, ValueError) == (error is vdb_bake.UsageError)
    assert not list(tmp_path.iterdir())  # no output anywhere


def test_photons_are_taken_and_refused_as_the_cli_takes_them(cli, cornell_scene, tmp_path):
    # One rule (the pipeline's photonCount) for `--photons TEXT` and photons=: the CLI takes
    # "1e3", so photons=1e3 (a float) bakes what photons=1000 bakes; 0, -5, 1.5, nan and 1e30
    # get the CLI's message (session 18's sweep: Python refused 1e3, and 0 and -5 got two other
    # texts, "photons: must be >= 1" and "photons: must not be negative").
    assert vdb_bake.bake(cornell_scene, photons=1e3, resolution=8).info == \
        vdb_bake.bake(cornell_scene, photons=1000, resolution=8).info
    out = str(tmp_path / "c.vdb")
    for value, text in ((0, "0"), (-5, "-5"), (1.5, "1.5"), (float("nan"), "nan"), (1e30, "1e30"),
                        (float("inf"), "inf"),
                        (2**41, str(2**41))):
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.bake(cornell_scene, photons=value, resolution=8)
        said = cli_error(cli, "bake", cornell_scene.source, "-o", out, "--resolution", "8", "--photons=" + text)
        assert str(e.value) == said.replace("photons: ", "photons: ", 1), (value, str(e.value), said)
    assert not list(tmp_path.iterdir())


def test_the_cli_and_python_refuse_these_values_with_one_text(cli, cornell_scene, tmp_path):
    # Sweep 19 found these said otherwise by the two (Python: "--voxel-size: must be a positive
    # finite number" for 0, "seed: must not be negative", "unknown mode ''", target_error=0
    # accepted); each is compared with the CLI's line, the flag's name turned into the argument's.
    out = str(tmp_path / "c.vdb")
    bake_cases = [("voxel_size", "--voxel-size", v) for v in (0.0, -1.0, float("nan"), float("inf"))]
    bake_cases += [("radius", "--radius", v) for v in (0.0, -1.0, float("inf"))]
    bake_cases += [("seed", "--seed", v) for v in (-1, 2**64)]
    bake_cases += [("target_error", "--target-error", v) for v in (0.0, 1.5, float("nan"))]
    bake_cases += [("grid_style", "--grid-style", "")]
    for name, flag, value in bake_cases:
        kwargs = {name: value}
        if name == "grid_style":
            kwargs["output"] = out
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.bake(cornell_scene, photons=1000, **kwargs)
        text = repr(value) if isinstance(value, float) else str(value)
        said = cli_error(cli, "bake", cornell_scene.source, "-o", out, "--photons", "1000", f"{flag}={text}")
        assert str(e.value) == said.replace(flag + ": ", name + ": ", 1), (name, value, str(e.value), said)
    png = str(tmp_path / "r.png")
    for name, flag in (("mode", "--mode"), ("filter", "--filter")):
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.render(cornell_scene, **{name: ""}, width=4, height=4, spp=1)
        said = cli_error(cli, "render", cornell_scene.source, "-o", png, f"{flag}=")
        assert str(e.value) == said.replace(flag + ": ", name + ": ", 1), (name, str(e.value), said)
    assert not list(tmp_path.iterdir())


def test_querying_an_unlit_cache_is_refused_as_rendering_it_is(cli, cornell_scene, tmp_path):
    # A voxelize output has no light: Cache.query answered zeros everywhere (sweep 19) where
    # render refuses it.
    unlit = str(tmp_path / "unlit.vdb")
    subprocess.run([cli, "voxelize", cornell_scene.source, "-o", unlit, "--resolution", "8", "--quiet"], check=True)
    cache = vdb_bake.Cache.load(unlit, scene=cornell_scene)
    p = np.float32([[278, 0, 278]])
    n = np.float32([[0, 1, 0]])
    with pytest.raises(vdb_bake.InputError, match=r": an unlit cache \(voxelized, no photons traced\); bake it with "
                                                  r"`vdb_bake bake`$"):
        cache.query(p, n)
    with pytest.raises(vdb_bake.InputError, match=r": an unlit cache \(voxelized, no photons traced\)"):
        vdb_bake.render(cornell_scene, cache, width=4, height=4, spp=1)


def test_values_the_cli_refuses_while_parsing_get_the_librarys_message(cornell_scene):
    with pytest.raises(vdb_bake.UsageError, match=r"^mode"):
        vdb_bake.render(cornell_scene, mode="ray")
    with pytest.raises(vdb_bake.UsageError, match=r"^camera"):
        vdb_bake.render(cornell_scene, camera="nope", mode="path", spp=1, width=4, height=4)


def test_a_cache_of_another_scene_is_refused(cli, cornell_bake, tmp_path):
    path = str(tmp_path / "c.vdb")
    cornell_bake.save(path)
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    other = vdb_bake.Scene.from_arrays(v, np.uint32([[0, 1, 2]]),
                                       point_lights=[{"position": (0, 0, 1), "power": (1, 1, 1)}])
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Cache.load(path, other)
    assert str(e.value).startswith(path + ": cache was baked from a different scene")
    # Read without a scene (for queries), it is checked against the scene render() is given.
    alone = vdb_bake.Cache.load(path)
    assert alone.scene is None
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.render(other, alone, camera={"eye": (0, 0, 3), "target": (0, 0, 0)}, width=8, height=8, spp=1)
    assert str(e.value).startswith(path + ": cache was baked from a different scene")


def test_bad_arrays_name_the_array_and_row():
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    light = [{"position": (0, 0, 1), "power": (1, 1, 1)}]
    with pytest.raises(vdb_bake.InputError, match=r"^<arrays>: triangles: row 0 references vertex 3 of 3$"):
        vdb_bake.Scene.from_arrays(v, np.uint32([[0, 1, 3]]), point_lights=light)
    with pytest.raises(vdb_bake.UsageError, match=r"^triangles: must be a C-contiguous \(N, 3\) uint32 array, got int64"):
        vdb_bake.Scene.from_arrays(v, np.array([[0, 1, 2]]), point_lights=light)
    with pytest.raises(vdb_bake.UsageError, match=r"^materials\[0\]: unknown key 'colour'"):
        vdb_bake.Scene.from_arrays(v, np.uint32([[0, 1, 2]]), materials=[{"colour": (1, 0, 0)}])
    with pytest.raises(vdb_bake.InputError, match=r"^<arrays>: scene has no lights"):
        s = vdb_bake.Scene.from_arrays(v, np.uint32([[0, 1, 2]]))
        vdb_bake.bake(s, photons=100, resolution=4)
    with pytest.raises(vdb_bake.UsageError, match=r"^point_lights\[0\].power: must be 3 numbers, got 2$"):
        vdb_bake.Scene.from_arrays(v, np.uint32([[0, 1, 2]]), point_lights=[{"power": (1, 2)}])


def test_a_kdtree_bake_needs_its_scene(cli, cornell_scene, tmp_path):
    # Cache.load(path) without a scene reads octree caches only: a kd-tree map is built in the
    # scene's units (pipeline loadCacheJob).
    path = str(tmp_path / "k.vdb")
    run = subprocess.run([cli, "bake", cornell_scene.source, "--cache-backend", "kdtree-knn",
                          "--photons", "20000", "-o", path, "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Cache.load(path)
    assert str(e.value) == path + ": a kdtree-knn bake is read with its scene (its tree is built in the scene's units)"
    assert vdb_bake.Cache.load(path, cornell_scene).info is not None


def test_material_bsdf_parameters_are_read_and_checked():
    # Issue #29: metallic, roughness, specular, ior and transmission, as the importers read them.
    v = np.float32([[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    t = np.uint32([[0, 1, 2]])

    def scene(**material):
        return vdb_bake.Scene.from_arrays(v, t, materials=[{"name": "m", **material}])

    lambert = scene().content_hash
    assert scene(roughness=0.3).content_hash == lambert  # no lobe but Lambert: roughness unused
    assert scene(metallic=1.0).content_hash != lambert
    assert scene(specular=0.5, ior=1.33).content_hash != scene(specular=0.5).content_hash
    with pytest.raises(vdb_bake.UsageError, match=r"^materials\[0\].roughness: must be in \[0, 1\], got 2.0$"):
        scene(roughness=2.0)
    with pytest.raises(vdb_bake.UsageError,
                       match=r"^materials\[0\].ior: must be an index of refraction in \[1, 1e6\], got 0.5$"):
        scene(ior=0.5)
    with pytest.raises(vdb_bake.UsageError, match=r"^materials\[0\].metallic: must be a number, got bool$"):
        scene(metallic=True)


# Issue #28: Scene.from_arrays and a JSON scene's material overrides take the same values (one
# rule, scene/scene.h's ValueRange, on the number as given): before, Python rounded to float
# first, so -1e-300 was taken as -0 and 1e300 refused as 'inf', and its ior had no upper bound.
MATERIAL_VALUES = [
    ("roughness", -1e-300, False), ("roughness", 1e300, False), ("roughness", 1 + 1e-12, False),
    ("roughness", 0.0, True), ("roughness", 1.0, True), ("metallic", float("nan"), False),
    ("ior", 1e6, True), ("ior", 1e6 * (1 + 1e-12), False), ("ior", 1.0, True), ("ior", 1 - 1e-12, False),
    ("albedo", [0.5, 1 + 1e-12, 0.5], False), ("albedo", [0.0, 1.0, 0.5], True),
    ("emission", [0.0, -1e-300, 0.0], False), ("emission", [1e30, 0.0, 0.0], True),
    ("emission", [1.0000001e30, 0.0, 0.0], False),
]


@pytest.mark.parametrize("key,value,accepted", MATERIAL_VALUES)
def test_python_and_json_materials_take_the_same_values(tmp_path, key, value, accepted):
    # A small triangle, so that an emission at its limit keeps the scene's power under its own.
    v = np.float32([[0, 0, 0], [1e-3, 0, 0], [0, 1e-3, 0]])
    t = np.uint32([[0, 1, 2]])
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nf 1 2 3\n")
    doc = {"meshes": [{"file": "t.obj", "material": {key: value}}],
           "point_lights": [{"position": [0, 0, 1], "power": 1}]}
    (tmp_path / "s.json").write_text(json.dumps(doc) if value == value else "")  # JSON has no NaN
    path = str(tmp_path / "s.json")
    if accepted:
        vdb_bake.Scene.from_arrays(v, t, materials=[{key: value}])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a metallic or glass part is said not to be used yet
            vdb_bake.Scene.load(path)
        return
    where = re.escape("materials[0]." + key) + (r"\[\d\]" if isinstance(value, list) else "")
    with pytest.raises(vdb_bake.UsageError, match="^" + where + ": must be "):
        vdb_bake.Scene.from_arrays(v, t, materials=[{key: value}])
    if value != value:
        return
    with pytest.raises(vdb_bake.InputError, match=r"^" + re.escape(path) + r": meshes\[0\]\.material\." + key +
                       r": must be "):
        vdb_bake.Scene.load(path)


# Session 18: a light's amount is checked as given on both ways in, with one text per kind
# (scene/material_ranges.h): a point light of 1e300 W was "power inf" in Python.
LIGHTS = {
    "point_lights": ({"position": [0, 0, 1]}, "power", "a power in [0, 1e+30] W"),
    "spot_lights": ({"position": [0, 0, 1], "direction": [0, 0, -1]}, "intensity",
                    "an intensity in [0, 1e+30] W/sr"),
    "directional_lights": ({"direction": [0, 0, -1]}, "irradiance", "an irradiance in [0, 1e+30] W/m^2"),
}


@pytest.mark.parametrize("kind", sorted(LIGHTS))
@pytest.mark.parametrize("value,accepted", [(1e300, False), (-1e-300, False), (1.0000001e30, False),
                                            (1e30, True), (0.0, True)])
def test_python_and_json_lights_take_the_same_amounts(tmp_path, kind, value, accepted):
    v = np.float32([[0, 0, 0], [1e-3, 0, 0], [0, 1e-3, 0]])
    t = np.uint32([[0, 1, 2]])
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 0.001 0 0\nv 0 0.001 0\nf 1 2 3\n")
    light, key, text = LIGHTS[kind]
    light = {**light, key: [0.0, value, 0.0]}
    (tmp_path / "s.json").write_text(json.dumps({"meshes": [{"file": "t.obj"}], kind: [light]}))
    python_light = {**light, "inner_angle": 0.0, "outer_angle": 0.5} if kind == "spot_lights" else light
    if accepted:
        for load in (lambda: vdb_bake.Scene.from_arrays(v, t, **{kind: [python_light]}),
                     lambda: vdb_bake.Scene.load(str(tmp_path / "s.json"))):
            try:
                load()
            except vdb_bake.Error as e:  # only the scene's total power may refuse it, not the range
                assert "must be " + text not in str(e), str(e)
        return
    with pytest.raises(vdb_bake.UsageError) as e:
        vdb_bake.Scene.from_arrays(v, t, **{kind: [python_light]})
    assert str(e.value).startswith(f"{kind}[0].{key}[1]: must be {text}, got "), str(e.value)
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(str(tmp_path / "s.json"))
    assert str(e.value) == f"{tmp_path / 's.json'}: {kind}[0].{key}: must be {text}", str(e.value)


def test_half_refuses_a_render_beyond_half_precision(cli, tmp_path):
    """render(..., half=True) and `render --half` refuse an image with a pixel beyond 65504 with
    one message, and write nothing (issue #28's sweep: OIIO stored such pixels as Inf, exit 0)."""
    from conftest import CORNELL
    for f in ("cornell_box.obj", "cornell_box.mtl"):
        (tmp_path / f).write_bytes((CORNELL.parent / f).read_bytes())
    scene_file = tmp_path / "bright.json"
    scene_file.write_text(json.dumps({
        "meters_per_unit": 0.001,
        "meshes": [{"file": "cornell_box.obj",
                    "materials": {"light": {"emission": [1e5, 1e5, 1e5]}}}]}))
    view = ["--eye", "278,273,-800", "--target", "278,273,0", "--fov", "39.3", "--width", "16",
            "--height", "16", "--spp", "1", "--photons", "5000", "--resolution", "16",
            "--mode", "direct"]
    message = cli_error(cli, "render", str(scene_file), "-o", str(tmp_path / "c.exr"), "--half", *view)
    assert re.fullmatch(re.escape(str(tmp_path / "c.exr")) + r": half: pixel \(\d+, \d+\) holds "
                        r"[0-9.e+]+, beyond half precision's 65504; write it without half", message), message
    scene = vdb_bake.Scene.load(str(scene_file))
    cache = vdb_bake.bake(scene, photons=5000, resolution=16)
    camera = {"eye": [278, 273, -800], "target": [278, 273, 0], "fov": 39.3}
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.render(scene, cache, camera=camera, width=16, height=16, spp=1, mode="direct",
                        output=str(tmp_path / "p.exr"), half=True)
    assert str(e.value).startswith(str(tmp_path / "p.exr") + ": half: pixel ("), str(e.value)
    assert not (tmp_path / "c.exr").exists() and not (tmp_path / "p.exr").exists()


def test_a_broken_png_texture_is_one_message_and_nothing_on_stderr(tmp_path):
    """Scene.load of an OBJ whose texture is a PNG cut short raises one InputError, and libpng's
    own "libpng error: ..." line no longer reaches stderr (it is part of the message)."""
    import struct
    import sys
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    rows = b"".join(b"\0" + bytes((x * 7 + y * 13) % 256 for x in range(64 * 3)) for y in range(64))
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 64, 64, 8, 2, 0, 0, 0)) +
           chunk(b"tEXt", b"Software\0test") + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
    (tmp_path / "q.mtl").write_text("newmtl tex\nKd 1 1 1\nmap_Kd cut.png\n")
    (tmp_path / "q.obj").write_text("mtllib q.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                    "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    script = ("import sys, vdb_bake\n"
              "try:\n    vdb_bake.Scene.load(sys.argv[1])\n"
              "except vdb_bake.InputError as e:\n    print(e)\n")
    for cut in (45, 200):
        (tmp_path / "cut.png").write_bytes(png[:cut])
        run = subprocess.run([sys.executable, "-c", script, str(tmp_path / "q.obj")],
                             capture_output=True, text=True)
        assert run.returncode == 0 and run.stderr == "", (cut, run.stderr)
        assert run.stdout.startswith(str(tmp_path / "cut.png") + ": texture of material 'tex': cannot read"), run.stdout
        assert "libpng error: " in run.stdout and run.stdout.count("\n") == 1, run.stdout
