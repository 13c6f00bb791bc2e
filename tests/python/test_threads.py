"""Two jobs at once in one process keep their own thread counts (the pipeline's per-job
tbb::task_arena), and give the bits they give alone."""
import threading

import pytest

import numpy as np
import vdb_bake


def test_two_jobs_at_once_keep_their_own_threads(cornell_scene):
    alone = {t: vdb_bake.bake(cornell_scene, photons=20000, resolution=32, seed=2, threads=t) for t in (1, 2)}
    first_reported = threading.Event()
    second_done = threading.Event()
    results, errors = {}, []

    def hold(stage, done, total):
        # The first job's progress is delivered on its calling thread; its job thread waits for
        # the delivery before it commits (JobObserver::beforeCommit), still inside its arena.
        first_reported.set()
        second_done.wait(timeout=60)

    def first():
        try:
            results[1] = vdb_bake.bake(cornell_scene, photons=20000, resolution=32, seed=2, threads=1,
                                       progress=hold)
        except Exception as e:  # reported below, not lost in the thread
            errors.append(e)

    def second():
        try:
            assert first_reported.wait(timeout=60), "the first job never reported"
            results[2] = vdb_bake.bake(cornell_scene, photons=20000, resolution=32, seed=2, threads=2)
        except Exception as e:
            errors.append(e)
        finally:
            second_done.set()

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors
    # A process-wide limit (tbb::global_control) gave the second job the first's 1 thread.
    assert results[1].stats["threads"] == 1
    assert results[2].stats["threads"] == 2
    lo, hi = cornell_scene.bounds
    rng = np.random.default_rng(4)
    p = (np.asarray(lo) + rng.random((2000, 3)) * (np.asarray(hi) - np.asarray(lo))).astype(np.float32)
    n = np.zeros((2000, 3), np.float32)
    n[:, 1] = 1
    for t in (1, 2):
        assert np.array_equal(results[t].query(p, n), alone[t].query(p, n))
    assert np.array_equal(alone[1].query(p, n), alone[2].query(p, n))


def test_render_stats_reach_python(cornell_scene, cornell_bake, tmp_path):
    stats = {"stale": 1}
    vdb_bake.render(cornell_scene, cornell_bake, spp=2, width=16, height=16, threads=1, stats=stats)
    assert "stale" not in stats
    assert stats["mode"] == "gather" and stats["width"] == 16 and stats["threads"] == 1
    assert stats["rays"]["primary"] == 16 * 16 * 2 and stats["cache_queries"] > 0
    path = tmp_path / "r.json"
    vdb_bake.render(cornell_scene, cornell_bake, spp=2, width=16, height=16, stats=str(path))
    import json
    assert json.loads(path.read_text())["rays"]["primary"] == 16 * 16 * 2


def test_render_stats_refuses_what_is_no_output(cornell_scene):
    small = dict(mode="path", spp=1, width=4, height=4)
    for bad, message in (("", "stats: must not be empty (a file path)"),
                         (42, "stats: must be a path (str, bytes or os.PathLike), got int"),
                         ("a\0b.json", "stats: contains a NUL byte"),
                         (cornell_scene.source, f"stats: {cornell_scene.source} is also the scene file")):
        with pytest.raises(vdb_bake.UsageError) as e:
            vdb_bake.render(cornell_scene, stats=bad, **small)
        assert str(e.value) == message
