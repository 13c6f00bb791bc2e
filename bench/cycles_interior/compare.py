#!/usr/bin/env python3
"""Compare a candidate render with a reference render (linear EXRs of the same size).

Run with the bench venv (flip-evaluator, numpy, OpenImageIO):
    ~/.cache/vdb_bake/bench-venv/bin/python compare.py CANDIDATE.exr REFERENCE.exr [--json OUT.json]
        [--png-dir DIR]

Metrics (all on the linear RGB radiance unless said otherwise):
  mean_ratio         mean luminance of the candidate / of the reference, luminance
                     Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec.709 / sRGB primaries, Blender's)
  mean_ratio_rgb     the same per channel (mean R, mean G, mean B)
  grid_ratio         4x4 grid of image regions (row 0 = top of the image), each the region's
                     mean luminance ratio; grid_worst_abs_dev = max |ratio - 1| over the 16
  rel_rmse           sqrt(mean over pixels and RGB of (x - ref)^2) / mean over pixels and RGB of ref
  flip_ldr           NVIDIA FLIP (flip-evaluator, LDR mode) on what a viewer sees: each image put
                     through Blender's "Standard" view transform (exposure 0, gamma 1: linear
                     clipped to [0, 1], then the sRGB transfer function), 67 pixels per degree.
                     Mean of the per-pixel error map, 0 = identical, 1 = maximally different.
  flip_hdr           (secondary) FLIP in HDR mode on the linear images (its own exposure range and
                     ACES tone mapper), for reference only.
"""
import argparse
import json
import os
import sys

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])


def read_exr(path):
    try:
        import OpenImageIO as oiio
    except ImportError:  # pragma: no cover
        import imageio.v3 as iio
        return np.asarray(iio.imread(path), dtype=np.float64)[..., :3]
    buf = oiio.ImageBuf(path)
    if buf.has_error:
        sys.exit(f"compare.py: cannot read {path}: {buf.geterror()}")
    px = buf.get_pixels(oiio.FLOAT)
    if px is None or px.size == 0:
        sys.exit(f"compare.py: cannot read pixels of {path}: {buf.geterror()}")
    names = list(buf.spec().channelnames)
    idx = [names.index(c) for c in ("R", "G", "B")] if all(c in names for c in "RGB") else [0, 1, 2]
    return np.asarray(px, dtype=np.float64)[..., idx]


def standard_view(lin):
    """Blender's 'Standard' view transform for an sRGB display, exposure 0, gamma 1, look None."""
    x = np.clip(lin, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def write_png(path, srgb01):
    import OpenImageIO as oiio
    srgb01 = np.ascontiguousarray(srgb01, dtype=np.float64)
    h, w, c = srgb01.shape
    out = oiio.ImageBuf(oiio.ImageSpec(w, h, c, oiio.UINT8))
    if not out.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c),
                          np.ascontiguousarray((np.clip(srgb01, 0, 1) * 255 + 0.5).astype(np.uint8))):
        sys.exit(f"compare.py: {path}: {out.geterror()}")
    if not out.write(path):
        sys.exit(f"compare.py: {path}: {out.geterror()}")


def compare(cand, ref, grid=4):
    if cand.shape != ref.shape:
        sys.exit(f"compare.py: sizes differ: candidate {cand.shape[1]}x{cand.shape[0]}, "
                 f"reference {ref.shape[1]}x{ref.shape[0]}")
    bad = ~np.isfinite(cand)
    res = {"width": int(ref.shape[1]), "height": int(ref.shape[0]),
           "nonfinite_candidate_values": int(bad.sum())}
    cand = np.where(bad, 0.0, cand)
    yc, yr = cand @ LUMA, ref @ LUMA
    res["mean_luminance_candidate"] = float(yc.mean())
    res["mean_luminance_reference"] = float(yr.mean())
    res["mean_ratio"] = float(yc.mean() / yr.mean())
    res["mean_ratio_rgb"] = [float(a) for a in cand.mean(axis=(0, 1)) / ref.mean(axis=(0, 1))]
    h, w = yr.shape
    rows = np.linspace(0, h, grid + 1).round().astype(int)
    cols = np.linspace(0, w, grid + 1).round().astype(int)
    g = [[float(yc[rows[i]:rows[i + 1], cols[j]:cols[j + 1]].mean()
               / yr[rows[i]:rows[i + 1], cols[j]:cols[j + 1]].mean()) for j in range(grid)]
         for i in range(grid)]
    res["grid_ratio"] = g
    dev = [(abs(g[i][j] - 1.0), i, j) for i in range(grid) for j in range(grid)]
    worst = max(dev)
    res["grid_worst_abs_dev"] = worst[0]
    res["grid_worst_region"] = {"row": worst[1], "col": worst[2], "ratio": g[worst[1]][worst[2]]}
    res["rel_rmse"] = float(np.sqrt(np.mean((cand - ref) ** 2)) / ref.mean())
    return res, cand


def flip_metrics(cand, ref, res):
    try:
        import flip_evaluator as flip
    except ImportError as e:
        res["flip_ldr"] = None
        res["flip_error"] = f"flip-evaluator not importable: {e}"
        return None
    r8 = standard_view(ref).astype(np.float32)
    c8 = standard_view(cand).astype(np.float32)
    emap, mean_ldr, params = flip.evaluate(r8, c8, "LDR", inputsRGB=True, applyMagma=True)
    res["flip_ldr"] = float(mean_ldr)
    res["flip_ldr_params"] = {k: (float(v) if isinstance(v, (int, float, np.floating)) else str(v))
                              for k, v in params.items()}
    _, mean_hdr, _ = flip.evaluate(ref.astype(np.float32), cand.astype(np.float32), "HDR",
                                   inputsRGB=False, applyMagma=False)
    res["flip_hdr"] = float(mean_hdr)
    return emap, r8, c8


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("candidate")
    ap.add_argument("reference")
    ap.add_argument("--json", help="write the metrics here (default: CANDIDATE_vs_REFERENCE.json beside the candidate)")
    ap.add_argument("--png-dir", help="also write sRGB previews and the FLIP error map (magma) here")
    a = ap.parse_args()
    cand, ref = read_exr(a.candidate), read_exr(a.reference)
    res, cand = compare(cand, ref)
    res = {"candidate": a.candidate, "reference": a.reference, **res}
    out = flip_metrics(cand, ref, res)
    cstem = os.path.splitext(os.path.basename(a.candidate))[0]
    rstem = os.path.splitext(os.path.basename(a.reference))[0]
    if a.png_dir and out is not None:
        os.makedirs(a.png_dir, exist_ok=True)
        emap, r8, c8 = out
        write_png(os.path.join(a.png_dir, f"{rstem}.png"), r8)
        write_png(os.path.join(a.png_dir, f"{cstem}.png"), c8)
        write_png(os.path.join(a.png_dir, f"flip_{cstem}_vs_{rstem}.png"), np.asarray(emap, dtype=np.float64))
    path = a.json or os.path.join(os.path.dirname(os.path.abspath(a.candidate)), f"{cstem}_vs_{rstem}.json")
    with open(path, "w") as f:
        json.dump(res, f, indent=2)

    print(f"{a.candidate} vs {a.reference} ({res['width']}x{res['height']})")
    print(f"  mean ratio (luminance)      {res['mean_ratio']:.4f}   per channel R G B "
          + " ".join(f"{v:.4f}" for v in res["mean_ratio_rgb"]))
    print("  4x4 region ratios (luminance, top row first):")
    for row in res["grid_ratio"]:
        print("    " + "  ".join(f"{v:6.3f}" for v in row))
    w = res["grid_worst_region"]
    print(f"  worst region |ratio-1|      {res['grid_worst_abs_dev']:.4f}  (row {w['row']}, col {w['col']}, ratio {w['ratio']:.4f})")
    print(f"  relRMSE (RGB)               {res['rel_rmse']:.4f}")
    if res.get("flip_ldr") is not None:
        print(f"  FLIP LDR (Standard view)    {res['flip_ldr']:.4f}")
        print(f"  FLIP HDR (secondary)        {res['flip_hdr']:.4f}")
    else:
        print(f"  FLIP: not computed ({res.get('flip_error')})")
    if res["nonfinite_candidate_values"]:
        print(f"  warning: {res['nonfinite_candidate_values']} non-finite candidate values (counted as 0)")
    print(f"  wrote {path}")


if __name__ == "__main__":
    main()
