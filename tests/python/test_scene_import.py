"""Scene import from Python (issue #28): textures with texels out of range, glTF cameras whose
yfov is not a float angle in (0, 180) degrees, malformed image data URIs, percent-encoded image
URIs and light/camera nodes of one name. Scene.load raises the CLI's message (one layer: both
call the scene job), checked against the CLI for the same file."""
import base64
import re
import json
import struct

import pytest

import vdb_bake
from conftest import cli_error


def write_pfm(path, rows):
    """A colour PFM (float RGB, little-endian: negative scale); rows top to bottom."""
    h, w = len(rows), len(rows[0])
    data = b"".join(struct.pack("<3f", *px) for row in reversed(rows) for px in row)  # PFM: bottom row first
    path.write_bytes(b"PF\n%d %d\n-1.0\n" % (w, h) + data)


def write_quad_obj(tmp_path, texture, kd=1.0):
    (tmp_path / "quad.mtl").write_text("newmtl tex\nKd %g %g %g\nmap_Kd %s\n" % (kd, kd, kd, texture))
    obj = tmp_path / "quad.obj"
    obj.write_text("mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                   "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    return str(obj)


@pytest.mark.parametrize("texel, message", [
    ((0.2, 2.0, 0.2), r"largest texel 2 \(channel G\) times the material's albedo 1 is above 1"),
    ((0.2, 1e30, 0.2), r"largest texel 1e\+30 \(channel G\)"),
    ((0.2, float("nan"), 0.2), r"texel \(1, 0\) channel 1 is nan; texels must be finite and >= 0"),
    ((0.2, -0.5, 0.2), r"texel \(1, 0\) channel 1 is -0.5; texels must be finite and >= 0"),
])
def test_float_texels_out_of_range_are_the_cli_message(cli, tmp_path, texel, message):
    write_pfm(tmp_path / "t.pfm", [[(0.5, 0.5, 0.5), texel], [(0, 0, 0), (1, 1, 1)]])
    obj = write_quad_obj(tmp_path, "t.pfm")
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(obj)
    assert str(e.value) == cli_error(cli, "bake", obj, "--photons", "1000", "-o", str(tmp_path / "o.vdb"))
    assert str(e.value).startswith(str(tmp_path / "t.pfm") + ": texture of material 'tex': ")

    assert re.search(message, str(e.value)), str(e.value)
    assert not (tmp_path / "o.vdb").exists()


def test_a_texel_above_1_under_a_factor_that_keeps_the_albedo_in_range_loads(tmp_path):
    write_pfm(tmp_path / "t.pfm", [[(2.0, 2.0, 2.0)]])
    assert vdb_bake.Scene.load(write_quad_obj(tmp_path, "t.pfm", kd=0.5)).triangle_count == 2


def quad_gltf(tmp_path, image_uri=None, nodes=(), cameras=(), lights=()):
    """A unit quad (with UVs) and optional baseColorTexture image, camera and light nodes."""
    pos = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
    uv = struct.pack("<8f", 0, 1, 1, 1, 1, 0, 0, 0)
    idx = struct.pack("<6H", 0, 1, 2, 0, 2, 3)
    binary = pos + uv + idx
    g = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": list(range(1 + len(nodes)))}],
        "nodes": [{"mesh": 0}] + list(nodes),
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2,
                                    "material": 0}]}],
        "materials": [{"name": "tex", "pbrMetallicRoughness": {"metallicFactor": 0}}],
        "buffers": [{"byteLength": len(binary),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                        {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                        {"buffer": 0, "byteOffset": 80, "byteLength": 12}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
                      {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}],
    }
    if image_uri is not None:
        g["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
        g["textures"] = [{"source": 0}]
        g["images"] = [{"uri": image_uri}]
    if cameras:
        g["cameras"] = list(cameras)
    if lights:
        g["extensionsUsed"] = ["KHR_lights_punctual"]
        g["extensions"] = {"KHR_lights_punctual": {"lights": list(lights)}}
    path = tmp_path / "quad.gltf"
    path.write_text(json.dumps(g))
    return str(path)


@pytest.mark.parametrize("yfov, shown", [(3.1415926, "3.1415926000000001 rad (180 degrees)"),
                                         (1e-300, "1e-300 rad (0 degrees)")])
def test_gltf_yfov_that_is_no_float_angle_names_the_file_and_camera(cli, tmp_path, yfov, shown):
    path = quad_gltf(tmp_path, nodes=[{"name": "Cam", "translation": [0.5, 0.5, 3], "camera": 0}],
                     cameras=[{"type": "perspective", "perspective": {"yfov": yfov}}])
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(path)
    assert str(e.value) == cli_error(cli, "render", path, "--mode", "path", "--spp", "1", "--width", "4",
                                     "--height", "4", "-o", str(tmp_path / "o.png"))
    assert str(e.value) == path + ": camera 'Cam': yfov " + shown + " is not in (0, pi) rad, (0, 180) degrees"
    assert "--fov" not in str(e.value)


def test_malformed_image_data_uri_names_the_material_and_image(cli, tmp_path):
    path = quad_gltf(tmp_path, image_uri="data:image/png;base64,iVBO*w==")
    with pytest.raises(vdb_bake.InputError) as e:
        vdb_bake.Scene.load(path)
    assert str(e.value) == cli_error(cli, "bake", path, "--photons", "1000", "-o", str(tmp_path / "o.vdb"))
    assert str(e.value).startswith(path + ": material 0 'tex': baseColorTexture images[0]: malformed data URI: "
                                          "base64 data has a character '*' at offset 4")


def test_percent_encoded_image_uri_is_decoded(tmp_path):
    # A 1x1 PNG, written by the CLI-independent route: the smallest valid file, by hand.
    import zlib
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 2, 0, 0, 0)) +
           chunk(b"IDAT", zlib.compress(b"\x00\x80\x80\x80")) + chunk(b"IEND", b""))
    (tmp_path / "my tex.png").write_bytes(png)
    scene = vdb_bake.Scene.load(quad_gltf(tmp_path, image_uri="my%20tex.png"))
    assert scene.triangle_count == 2


def test_light_and_camera_nodes_of_one_name_load(tmp_path):
    path = quad_gltf(tmp_path,
                     nodes=[{"name": "L", "translation": [0, 0, 1], "extensions": {"KHR_lights_punctual": {"light": 0}}},
                            {"name": "L", "translation": [0, 0, 2], "extensions": {"KHR_lights_punctual": {"light": 0}}},
                            {"name": "C", "translation": [0.5, 0.5, 3], "camera": 0},
                            {"name": "C", "translation": [0.5, 0.5, 4], "camera": 0}],
                     cameras=[{"type": "perspective", "perspective": {"yfov": 0.8}}],
                     lights=[{"type": "point", "intensity": 100}])
    scene = vdb_bake.Scene.load(path)
    assert scene.cameras == ["C", "C.2"]
    assert scene.triangle_count == 2
