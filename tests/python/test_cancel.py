"""Ctrl-C during a long call: SIGINT (sent to the process, as a terminal does) stops the bake
or render, raises KeyboardInterrupt and leaves no output file and no temporary file; the
module works normally afterwards."""
import os
import signal
import threading
import time

import pytest

import vdb_bake


def interrupt_when(started, sent, delay=0.3):
    """Sends SIGINT to this process once started is set (the job is running), from a thread;
    appends the time it was sent to sent."""
    def run():
        deadline = time.monotonic() + 60
        while not started.is_set() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(delay)
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def test_ctrl_c_cancels_a_bake_and_leaves_no_file(cornell_scene, tmp_path):
    out = tmp_path / "bake.vdb"
    started = threading.Event()
    stages = []

    def progress(stage, done, total):
        stages.append(stage)
        if stage.startswith("photons") or "photon" in stage:
            started.set()

    sent = []
    t = interrupt_when(started, sent)
    with pytest.raises(KeyboardInterrupt):
        # 1e8 photons: minutes of work, far longer than the test lasts (ctest's timeout would
        # fail it if the interrupt were not seen).
        vdb_bake.bake(cornell_scene, photons=100_000_000, resolution=64, output=str(out), progress=progress)
    stopped = time.monotonic()
    t.join()
    assert started.is_set(), f"no photon stage seen: {sorted(set(stages))}"
    print(f"bake stopped {1e3 * (stopped - sent[0]):.0f} ms after SIGINT")
    assert list(tmp_path.iterdir()) == []  # neither the file nor a temporary one
    # The module is usable afterwards.
    assert vdb_bake.bake(cornell_scene, photons=2000, resolution=16).info["photons"] == 2000


def test_ctrl_c_cancels_a_render(cornell_scene, tmp_path):
    out = tmp_path / "frame.exr"
    started = threading.Event()
    sent = []
    t = interrupt_when(started, sent, delay=0.2)
    with pytest.raises(KeyboardInterrupt):
        vdb_bake.render(cornell_scene, mode="path", spp=4096, width=256, height=256,
                        output=str(out), progress=lambda stage, done, total: started.set())
    stopped = time.monotonic()
    t.join()
    print(f"render stopped {1e3 * (stopped - sent[0]):.0f} ms after SIGINT")
    assert list(tmp_path.iterdir()) == []


def test_an_exception_in_the_progress_callable_stops_the_bake(cornell_scene, tmp_path):
    out = tmp_path / "bake.vdb"

    def progress(stage, done, total):
        if done > 0:
            raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="^stop here$"):
        vdb_bake.bake(cornell_scene, photons=100_000_000, resolution=64, output=str(out), progress=progress)
    assert list(tmp_path.iterdir()) == []
