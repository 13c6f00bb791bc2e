"""The wheel of `pip install .` (pyproject.toml), as installed in a fresh venv: run by
run_wheel.sh with the venv's python, from a directory outside the source tree.

Checks what the wheel installed (from its RECORD): the extension module, its stubs beside it and
as the PEP 561 stub package vdb_bake-stubs, the image module in vdb_bake.libs/, and nothing else
of ours (no CLI, headers, static library or sources); that `import vdb_bake` is that module, of
the version in src/vdb_bake/version.h; then bakes the bundled Cornell box (copied here), checks
the bake's stats, renders it to a PNG and an EXR, and checks that the PNG holds exactly the
returned image (8-bit sRGB, decoded here), lit, and that the image module the library loaded is
the wheel's (not the build tree's, which it would find too).

Usage: in_wheel.py SOURCE_DIR"""
import importlib.metadata
import os
import pathlib
import re
import shutil
import struct
import sys
import sysconfig
import zlib

source = pathlib.Path(sys.argv[1]).resolve()


def check(cond, msg):
    if not cond:
        print(f"FAIL: {msg}", file=sys.stderr)
        sys.exit(1)


here = pathlib.Path.cwd().resolve()
check(source not in here.parents and here != source, f"run from {here}, inside the source tree")
platlib = pathlib.Path(sysconfig.get_paths()["platlib"]).resolve()

# --- what the wheel installed ---------------------------------------------------------------------
try:
    dist = importlib.metadata.distribution("vdb_bake")
except importlib.metadata.PackageNotFoundError:
    check(False, "no vdb_bake distribution installed in this venv")
version = re.search(r'kVersion = "([^"]+)"', (source / "src/vdb_bake/version.h").read_text()).group(1)
check(dist.version == version, f"wheel version {dist.version}, version.h says {version}")
ext = sysconfig.get_config_var("EXT_SUFFIX")
ours = sorted(str(f) for f in dist.files if not str(f).startswith(f"vdb_bake-{version}.dist-info/"))
want = sorted([f"vdb_bake{ext}", "vdb_bake.pyi", "vdb_bake-stubs/__init__.pyi",
               "vdb_bake.libs/libvdb_bake_image.so"])
check(ours == want, f"the wheel installed {ours}, want {want}")
for f in want:
    check((platlib / f).is_file(), f"{platlib / f} is missing")
stubs = (source / "python/vdb_bake.pyi").read_bytes()
for f in ("vdb_bake.pyi", "vdb_bake-stubs/__init__.pyi"):
    check((platlib / f).read_bytes() == stubs, f"{f} is not python/vdb_bake.pyi")
check(any(str(f) == f"vdb_bake-{version}.dist-info/WHEEL" for f in dist.files), "no WHEEL file")
tag = (platlib / f"vdb_bake-{version}.dist-info/WHEEL").read_text()
check("Root-Is-Purelib: false" in tag, tag)

import numpy as np  # noqa: E402

import vdb_bake  # noqa: E402

check(pathlib.Path(vdb_bake.__file__).resolve() == platlib / f"vdb_bake{ext}",
      f"imported {vdb_bake.__file__}, not the wheel's module in {platlib}")
check(vdb_bake.__version__ == version, vdb_bake.__version__)


def image_modules():
    with open("/proc/self/maps") as f:
        return sorted({l.split(None, 5)[5].strip() for l in f
                       if len(l.split(None, 5)) == 6 and "libvdb_bake_image" in l})


check(image_modules() == [], f"the image module is loaded before any image: {image_modules()}")

# --- the Cornell box, baked and rendered ----------------------------------------------------------
shutil.copytree(source / "data/cornell", here / "cornell")
scene = vdb_bake.Scene.load(str(here / "cornell/cornell.json"))
photons = 20000
cache = vdb_bake.bake(scene, photons=photons, resolution=32, seed=5, output=str(here / "cornell.vdb"))
stats = cache.stats
print("bake stats:", {k: stats[k] for k in ("photons_emitted", "hits_splatted", "voxels", "clusters")
                      if k in stats})
check(stats.get("photons_emitted") == photons, f"photons_emitted {stats.get('photons_emitted')}")
check(stats.get("hits_splatted", 0) > photons // 2, f"hits_splatted {stats.get('hits_splatted')}")
check(stats.get("voxels", 0) > 1000 and stats.get("clusters", 0) >= stats["voxels"], stats)
check(cache.info["photons"] == photons and cache.info["resolution"] == 32, cache.info)
check((here / "cornell.vdb").stat().st_size > 10000, "no bake file")
# The floor under the light (mm, y up), lit from above.
e = cache.query(np.float32([[278, 0, 279]]), np.float32([[0, 1, 0]]))
check(e.shape == (1, 3) and (e > 0).all() and np.isfinite(e).all(), f"floor irradiance {e}")

W, H = 48, 40
png, exr = here / "cornell.png", here / "cornell.exr"
image = vdb_bake.render(scene, cache, width=W, height=H, spp=4, output=[str(png), str(exr)])
check(image.shape == (H, W, 3) and image.dtype == np.float32, (image.shape, image.dtype))
check(np.isfinite(image).all() and image.mean() > 0.01, f"image mean {image.mean()}")


def read_png(path):
    """(height, width, channels) uint8 of an 8-bit non-interlaced PNG (RGB or RGBA)."""
    data = path.read_bytes()
    check(data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG")
    pos, idat, head = 8, b"", None
    while pos < len(data):
        (n,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            head = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, color, _, _, interlace = head
    check(depth == 8 and color in (2, 6) and interlace == 0, f"{path}: PNG header {head}")
    ch = 3 if color == 2 else 4
    raw, stride = zlib.decompress(idat), w * ch
    out = np.zeros((h, stride), dtype=np.int32)
    for y in range(h):
        f, line = raw[y * (stride + 1)], np.frombuffer(raw, np.uint8, stride, y * (stride + 1) + 1).astype(np.int32)
        prev = out[y - 1] if y else np.zeros(stride, np.int32)
        row = out[y]
        for x in range(stride):
            a = row[x - ch] if x >= ch else 0
            b, c = prev[x], prev[x - ch] if x >= ch else 0
            if f == 0:
                p = 0
            elif f == 1:
                p = a
            elif f == 2:
                p = b
            elif f == 3:
                p = (a + b) // 2
            else:  # Paeth
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            row[x] = (line[x] + p) & 0xFF
    return out.reshape(h, w, ch).astype(np.uint8)


pixels = read_png(png)
check(pixels.shape[:2] == (H, W), f"{png}: {pixels.shape}")
v = np.clip(image.astype(np.float64), 0.0, 1.0)
srgb = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
diff = np.abs(pixels[..., :3].astype(np.int32) - np.rint(srgb * 255).astype(np.int32))
check(diff.max() <= 1, f"{png} differs from the returned image by {diff.max()} of 255")
check((pixels[..., :3] > 0).mean() > 0.5, f"{png} is mostly black")
check(exr.read_bytes()[:4] == b"\x76\x2f\x31\x01" and exr.stat().st_size > W * H * 3,
      f"{exr}: not an OpenEXR file with the frame")
loaded = image_modules()
want_image = str(platlib / "vdb_bake.libs/libvdb_bake_image.so")
check(loaded == [want_image], f"the library loaded the image module {loaded}, not the wheel's {want_image}")
print(f"wheel: vdb_bake {version} for {sys.implementation.cache_tag} in {platlib}: bake of "
      f"{photons} photons ({stats['voxels']} voxels), {W}x{H} PNG (= the returned image, mean "
      f"{image.mean():.3g}) and EXR written, image module {want_image}")
