#!/usr/bin/env python3
"""Writes the USD tests' small textured scene into DIR: a JSON scene (a point light) over an OBJ of
three quads with UVs whose materials have awkward names ("wood grain", "1st coat/paint" and
"wood_grain", which sanitizes to the first one's prim name), the first textured from a 4 x 4 PNG
in a folder with a space ("tex dir/wood grain.png", set by the JSON scene), and a glTF triangle
whose material name needs escaping (GLTF_MATERIAL). Usage:
make_textured_scene.py DIR"""
import base64
import json
import pathlib
import struct
import sys
import zlib


# The glTF material's name (tests/export/usd_core_test.py checks it comes back from the stage).
GLTF_MATERIAL = 'odd "name"\\ \n\tm\u00e4t\x01'


def png(width, height, rgb):
    """An 8-bit RGB PNG of rows of (r, g, b) tuples."""
    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in rgb)

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + \
            struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) + \
        chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def main(out):
    out.mkdir(parents=True, exist_ok=True)
    (out / "tex dir").mkdir(exist_ok=True)
    rows = [[(200, 120 + 30 * ((x + y) % 2), 60) for x in range(4)] for y in range(4)]
    (out / "tex dir" / "wood grain.png").write_bytes(png(4, 4, rows))
    (out / "quads.mtl").write_text(
        "newmtl wood grain\nKd 1 1 1\n\n"
        "newmtl 1st coat/paint\nKd 0.5 0.5 0.5\n\n"
        "newmtl wood_grain\nKd 0.2 0.6 0.2\n")
    # A floor (y = 0, facing up) and two walls, each a quad of two counter-clockwise triangles.
    quads = [("wood grain", [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)]),
             ("1st coat/paint", [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]),
             ("wood_grain", [(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)])]
    lines = ["mtllib quads.mtl"]
    for i, (_, corners) in enumerate(quads):
        lines += ["v %g %g %g" % c for c in corners]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    for i, (name, _) in enumerate(quads):
        b = 4 * i
        lines += ["usemtl " + name,
                  "f %d/1 %d/2 %d/3" % (b + 1, b + 2, b + 3),
                  "f %d/1 %d/3 %d/4" % (b + 1, b + 3, b + 4)]
    (out / "quads.obj").write_text("\n".join(lines) + "\n")
    # A glTF triangle whose material name needs escaping in a USD string (quote, backslash,
    # newline, tab, non-ASCII, a control character): glTF names may hold anything.
    positions = struct.pack("<9f", 0.2, 0.5, 0.2, 0.8, 0.5, 0.2, 0.5, 0.5, 0.8)
    gltf = {"asset": {"version": "2.0"},
            "buffers": [{"byteLength": len(positions),
                         "uri": "data:application/octet-stream;base64," +
                                base64.b64encode(positions).decode()}],
            "bufferViews": [{"buffer": 0, "byteLength": len(positions)}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0.2, 0.5, 0.2], "max": [0.8, 0.5, 0.8]}],
            "materials": [{"name": GLTF_MATERIAL,
                           "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.3, 0.9, 1],
                                                    "metallicFactor": 0}}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
            "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0}
    (out / "tri.gltf").write_text(json.dumps(gltf, indent=1) + "\n")
    scene = {"meters_per_unit": 1.0,
             "meshes": [{"file": "quads.obj",
                         "materials": {"wood grain": {"albedo_texture": "tex dir/wood grain.png"}}},
                        {"file": "tri.gltf"}],
             "point_lights": [{"position": [0.5, 0.8, 0.5], "power": 20}]}
    (out / "scene.json").write_text(json.dumps(scene, indent=2) + "\n")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]))
