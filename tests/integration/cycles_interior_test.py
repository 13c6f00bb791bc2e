"""Issue #29's "Done when" check, measured: the interior of bench/cycles_interior (Principled
walls, a glossy wood floor, a rough gold sphere, an emissive ceiling panel, a point light, a
soft-edged spot and a camera, built in bpy by build_room.py and exported with Blender's glTF
exporter) rendered by Cycles and by vdb_bake at its defaults, compared by the benchmark's own
metrics (bench/cycles_interior/compare.py: Rec.709 luminance, 4 x 4 regions, row 0 at the top).

Usage (the bpy venv's python, scripts/install-bpy.sh; run_cycles_interior.sh makes the images):
    cycles_interior_test.py CYCLES.exr VDB_BAKE.exr [--mean-tol T] [--region-tol R]
        fails unless the mean luminance ratio is within T of 1, every region's ratio within R of
        1 and every vdb_bake pixel is finite

The tolerances are the issue's: mean within 3 %, each region within 10 %. The Cycles image is a
reference with noise of its own, so the test is not flaky only if that noise is far below them:
at 128 x 96 and 512 spp, two renders with seeds 0 and 1 (measured once by hand, 2026-12-24) differ
by 0.03 % in the mean and by at most 0.36 % in a region (so about 0.25 % per image), a thirtieth
of the region tolerance. Both renderers have fixed seeds: the same binaries give the same numbers.
"""
import argparse
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench",
                                "cycles_interior"))
from compare import compare  # noqa: E402 (the benchmark's metrics, one definition)


def load(path):
    """Linear RGB, rows top to bottom, as float64 (h, w, 3)."""
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    if not img.is_float:
        sys.exit(f"cycles_interior: {path} is not a float image")
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)  # RGBA rows bottom to top
    return px.reshape(h, w, 4)[::-1, :, :3].astype(np.float64)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cycles")
    ap.add_argument("ours")
    ap.add_argument("--mean-tol", type=float, default=0.03)
    ap.add_argument("--region-tol", type=float, default=0.10)
    a = ap.parse_args()
    res, _ = compare(load(a.ours), load(a.cycles))
    print(f"cycles_interior: {res['width']}x{res['height']}, mean luminance Cycles "
          f"{res['mean_luminance_reference']:.5g}, vdb_bake {res['mean_luminance_candidate']:.5g}")
    print(f"cycles_interior: mean ratio {res['mean_ratio']:.4f} (limit 1 +- {a.mean_tol}), "
          "per channel R G B " + " ".join(f"{v:.4f}" for v in res["mean_ratio_rgb"]))
    for row in res["grid_ratio"]:
        print("cycles_interior: region ratios " + " ".join(f"{r:.3f}" for r in row))
    w = res["grid_worst_region"]
    print(f"cycles_interior: worst region |ratio - 1| = {res['grid_worst_abs_dev']:.4f} "
          f"(row {w['row']} from the top, col {w['col']}; limit {a.region_tol})")
    bad = []
    if res["nonfinite_candidate_values"]:
        bad.append(f"{res['nonfinite_candidate_values']} non-finite vdb_bake values")
    if not abs(res["mean_ratio"] - 1.0) <= a.mean_tol:
        bad.append(f"mean ratio {res['mean_ratio']:.4f} outside 1 +- {a.mean_tol}")
    if not res["grid_worst_abs_dev"] <= a.region_tol:
        bad.append(f"worst region {w['ratio']:.4f} outside 1 +- {a.region_tol}")
    if bad:
        print("cycles_interior: FAIL: " + "; ".join(bad), file=sys.stderr)
        sys.exit(1)
    print("cycles_interior: PASS")


main()
