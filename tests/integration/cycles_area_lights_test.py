"""Blender's area lights, vdb_bake against Cycles: the closed room of cycles_area_lights.py (Lambert
walls, a glossy metal box, lit only by a rectangle, a disk and an ellipse area light, one of them
scaled unequally, one scaled uniformly) rendered by Cycles and by vdb_bake from the JSON scene
the script writes, compared by bench/cycles_interior/compare.py's metrics (Rec.709 luminance,
4 x 4 regions, row 0 at the top).

Usage (the bpy venv's python, scripts/install-bpy.sh; run_cycles_area_lights.sh makes the images):
    cycles_area_lights_test.py CYCLES.exr VDB_BAKE.exr [--path VDB_BAKE_PATH.exr]
        [--mean-tol T] [--region-tol R] [--tag NAME]
        fails unless, for VDB_BAKE.exr (vdb_bake's defaults: final gather from a bake) and for
        VDB_BAKE_PATH.exr when given (vdb_bake's path tracer, no cache), the mean luminance ratio
        is within T of 1, every region's ratio within R of 1 and every pixel is finite

The tolerances are issue #29's: mean within 3 %, each region within 10 %. The path-traced image
separates the cache's error from a disagreement about the lights themselves (their radiance,
size, orientation, visibility): it shares no code with the bake but the scene and the BSDF, so
a ratio away from 1 in both images is the lights' convention, in the default image only the cache.

The Cycles image is a reference with noise of its own (measured once by hand, 2026-12-24, at
128 x 96, 1024 spp, seeds 0 and 1; see run_cycles_area_lights.sh): far below the tolerances.
Both renderers have fixed seeds: the same binaries give the same numbers.
"""
import argparse
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench",
                                "cycles_interior"))
from compare import compare  # noqa: E402 (the benchmark's metrics, one definition)

TAG = "cycles_area_lights"  # --tag: the test it serves (cycles_blender_interior uses it too)


def load(path):
    """Linear RGB, rows top to bottom, as float64 (h, w, 3)."""
    img = bpy.data.images.load(path, check_existing=False)
    img.colorspace_settings.name = "Non-Color"
    if not img.is_float:
        sys.exit(f"{TAG}: {path} is not a float image")
    w, h = img.size
    px = np.empty(w * h * 4, dtype=np.float32)
    img.pixels.foreach_get(px)  # RGBA rows bottom to top
    return px.reshape(h, w, 4)[::-1, :, :3].astype(np.float64)


def check(label, ours, ref, mean_tol, region_tol):
    """Print the comparison of @p ours with the Cycles image @p ref; return the failures."""
    res, _ = compare(ours, ref)
    print(f"{TAG}: [{label}] {res['width']}x{res['height']}, mean luminance Cycles "
          f"{res['mean_luminance_reference']:.5g}, vdb_bake {res['mean_luminance_candidate']:.5g}")
    print(f"{TAG}: [{label}] mean ratio {res['mean_ratio']:.4f} (limit 1 +- {mean_tol}), "
          "per channel R G B " + " ".join(f"{v:.4f}" for v in res["mean_ratio_rgb"]))
    for row in res["grid_ratio"]:
        print(f"{TAG}: [{label}] region ratios " + " ".join(f"{r:.3f}" for r in row))
    w = res["grid_worst_region"]
    print(f"{TAG}: [{label}] worst region |ratio - 1| = {res['grid_worst_abs_dev']:.4f} "
          f"(row {w['row']} from the top, col {w['col']}; limit {region_tol}); "
          f"relRMSE {res['rel_rmse']:.4f}")
    bad = []
    if res["nonfinite_candidate_values"]:
        bad.append(f"{label}: {res['nonfinite_candidate_values']} non-finite vdb_bake values")
    if not abs(res["mean_ratio"] - 1.0) <= mean_tol:
        bad.append(f"{label}: mean ratio {res['mean_ratio']:.4f} outside 1 +- {mean_tol}")
    if not res["grid_worst_abs_dev"] <= region_tol:
        bad.append(f"{label}: worst region {w['ratio']:.4f} outside 1 +- {region_tol}")
    return bad


def main():
    global TAG
    ap = argparse.ArgumentParser()
    ap.add_argument("cycles")
    ap.add_argument("ours", help="vdb_bake render at its defaults (final gather from the bake)")
    ap.add_argument("--path", help="vdb_bake render --mode path (no cache)")
    ap.add_argument("--mean-tol", type=float, default=0.03)
    ap.add_argument("--region-tol", type=float, default=0.10)
    ap.add_argument("--tag", default=TAG, help="the name its lines start with")
    a = ap.parse_args()
    TAG = a.tag
    ref = load(a.cycles)
    if not np.isfinite(ref).all():
        sys.exit(f"{TAG}: the Cycles image {a.cycles} has non-finite values")
    bad = check("default", load(a.ours), ref, a.mean_tol, a.region_tol)
    if a.path:
        bad += check("path", load(a.path), ref, a.mean_tol, a.region_tol)
    if bad:
        print(f"{TAG}: FAIL: " + "; ".join(bad), file=sys.stderr)
        sys.exit(1)
    print(f"{TAG}: PASS")


main()
