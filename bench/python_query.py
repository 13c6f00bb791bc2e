#!/usr/bin/env python3
"""Times vdb_bake's Cache.query (the Python module, issue #20) on the million points that
bench_query_job wrote (VDB_BAKE_BENCH_QUERY_DIR, default ./bench_query_job): the same cache and
points as its BM_LookupBatchMillion / BM_QueryJobMillion, and checks that the answers are the
C++ single lookups' bit for bit (so the timed call does the real work). A benchmark, not a test.

Usage: PYTHONPATH=build/python /usr/bin/python3 bench/python_query.py [DIR] [--repeat N]"""
import argparse
import os
import time

import numpy as np

import vdb_bake


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=os.environ.get("VDB_BAKE_BENCH_QUERY_DIR", "bench_query_job"))
    ap.add_argument("--repeat", type=int, default=7, help="timed calls per thread count (best is reported)")
    a = ap.parse_args()
    scene = vdb_bake.Scene.load(open(os.path.join(a.dir, "scene.txt")).read().strip())
    cache = vdb_bake.Cache.load(os.path.join(a.dir, "cornell.vdb"), scene)
    p = np.fromfile(os.path.join(a.dir, "points.f32"), dtype=np.float32).reshape(-1, 3)
    n = np.fromfile(os.path.join(a.dir, "normals.f32"), dtype=np.float32).reshape(-1, 3)
    ref = np.fromfile(os.path.join(a.dir, "irradiance.f32"), dtype=np.float32).reshape(-1, 3)
    out = np.empty_like(p)
    print(f"{len(p)} points, {cache}")
    for threads in (1, 2):
        times = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            cache.query(p, n, threads=threads, out=out)
            times.append(time.perf_counter() - t0)
        assert np.array_equal(out, ref), "Cache.query differs from the C++ lookups"
        fresh = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            e = cache.query(p, n, threads=threads)
            fresh.append(time.perf_counter() - t0)
        assert np.array_equal(e, ref)
        print(f"threads {threads}: Cache.query(out=...) best {min(times) * 1e3:.1f} ms = "
              f"{min(times) / len(p) * 1e9:.1f} ns/point (median {np.median(times) * 1e3:.1f} ms); "
              f"new result array best {min(fresh) * 1e3:.1f} ms = {min(fresh) / len(p) * 1e9:.1f} ns/point")


if __name__ == "__main__":
    main()
