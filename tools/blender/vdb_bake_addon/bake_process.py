"""Runs `vdb_bake bake` as a child process and turns what it prints into progress.

No bpy here: the operators (``__init__.py``) poll a BakeProcess from a modal timer, or loop over
it synchronously (``execute``: background mode, scripts). vdb_bake prints, on stderr when it is
not a terminal (src/vdb_bake/util/progress.cpp), ``photons: 40% (ETA 3.0s)`` at each tenth of a
progress bar after its first second and ``photons: done in 4.2s`` at the end; with --verbose
also ``vdb_bake: stage NAME: S s`` as each stage ends; on failure one line
(``vdb_bake: error: ...`` or ``vdb_bake: FILE: ...``) and a non-zero exit.
"""
import os
import queue
import re
import signal
import subprocess
import threading

_PERCENT = re.compile(r"^(?P<label>[A-Za-z][\w +-]*): (?P<pct>\d+)% \(ETA ")
_DONE = re.compile(r"^(?P<label>[A-Za-z][\w +-]*): done in ")
_STAGE = re.compile(r"^vdb_bake: stage (?P<stage>[\w+ -]+): ")
# Overall fraction at the end of each stage of a bake (photon tracing is nearly all of it).
_STAGE_END = {"load": 0.02, "bvh": 0.03, "voxelize": 0.08, "trace+splat": 0.95, "write": 0.99}
_PHOTONS = (0.08, 0.95)


def bake_command(executable, scene, output, resolution, photons, seed=1, threads=0, extra=()):
    cmd = [executable, "bake", scene, "-o", output, "--resolution", str(int(resolution)),
           "--photons", str(int(photons)), "--seed", str(int(seed)), "--verbose"]
    if threads:
        cmd += ["--threads", str(int(threads))]
    return cmd + list(extra)


class BakeProcess:
    """One running bake. poll() reads what arrived and returns True while it runs; afterwards
    ``returncode``, ``error`` (vdb_bake's one-line message, or None) and ``stdout_lines``."""

    def __init__(self, cmd, cwd=None):
        self.cmd = list(cmd)
        self.fraction = 0.0
        self.status = "starting vdb_bake"
        self.returncode = None
        self.error = None
        self.stdout_lines = []
        self.stderr_lines = []
        self.fractions = []  # every fraction reported, in order (for tests and logs)
        self._lines = queue.Queue()
        try:
            self._proc = subprocess.Popen(self.cmd, cwd=cwd, stdin=subprocess.DEVNULL,
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                          text=True, bufsize=1)
        except OSError as e:
            raise RuntimeError(f"cannot run {self.cmd[0]}: {e.strerror or e}") from e
        self._readers = [threading.Thread(target=self._read, args=(s, name), daemon=True)
                         for s, name in ((self._proc.stdout, "out"), (self._proc.stderr, "err"))]
        for t in self._readers:
            t.start()

    def _read(self, stream, name):
        for line in stream:
            self._lines.put((name, line.rstrip("\n")))
        stream.close()

    def _set(self, fraction, status):
        if fraction > self.fraction:
            self.fraction = fraction
            self.fractions.append(fraction)
        self.status = status

    def _parse(self, name, line):
        if name == "out":
            self.stdout_lines.append(line)
            return
        self.stderr_lines.append(line)
        m = _PERCENT.match(line)
        if m and m.group("label") == "photons":
            lo, hi = _PHOTONS
            pct = int(m.group("pct"))
            self._set(lo + (hi - lo) * pct / 100.0, f"tracing photons: {pct}%")
            return
        m = _DONE.match(line)
        if m and m.group("label") == "photons":
            self._set(_PHOTONS[1], "photons traced, writing the bake")
            return
        m = _STAGE.match(line)
        if m and m.group("stage") in _STAGE_END:
            stage = m.group("stage")
            self._set(_STAGE_END[stage], f"{stage} done")

    def poll(self):
        while True:
            try:
                name, line = self._lines.get_nowait()
            except queue.Empty:
                break
            self._parse(name, line)
        if self.returncode is None and self._proc.poll() is not None:
            for t in self._readers:
                t.join()
            while not self._lines.empty():
                self._parse(*self._lines.get_nowait())
            self.returncode = self._proc.returncode
            if self.returncode == 0:
                self._set(1.0, "bake finished")
            else:  # vdb_bake's one error line is its last on stderr
                tail = [l for l in self.stderr_lines if l.strip()]
                self.error = tail[-1] if tail else f"vdb_bake exited with code {self.returncode}"
        return self.returncode is None

    def cancel(self):
        """SIGTERM: vdb_bake stops and leaves no partial output (its signal handler)."""
        if self._proc.poll() is None:
            self._proc.send_signal(signal.SIGTERM if os.name == "posix" else signal.SIGINT)
        self._proc.wait()
        self.poll()


class _Cancelled(Exception):
    """Raised in the bake's progress callable to stop it (vdb_bake then leaves no file)."""


class ModuleBake:
    """The same interface as BakeProcess for a bake run in Blender's own process by the vdb_bake
    Python module (``import vdb_bake``, python/ of the vdb_bake build) instead of the CLI:
    vdb_bake.bake() runs on a thread (it releases the GIL while it works, so Blender stays
    responsive), its progress(stage, done, total) calls become ``fraction`` and ``status``,
    cancel() makes the next progress call raise, which stops the bake without leaving a file.
    ``error`` is vdb_bake's one-line message as the CLI prints it (``vdb_bake: error: ...``)."""

    def __init__(self, module, scene, output, resolution, photons, seed=1, threads=0):
        self.cmd = ["import vdb_bake", "bake", scene, "-o", output]
        self.fraction = 0.0
        self.status = "starting vdb_bake (python module)"
        self.returncode = None
        self.error = None
        self.stdout_lines = []
        self.stderr_lines = []
        self.fractions = []
        self._events = queue.Queue()
        self._cancel = threading.Event()
        self._done = None  # (returncode, error) once the thread ends
        self._thread = threading.Thread(
            target=self._run, args=(module, scene, output, int(resolution), int(photons), int(seed), int(threads)),
            daemon=True)
        self._thread.start()

    def _progress(self, stage, done, total):
        if self._cancel.is_set():
            raise _Cancelled()
        self._events.put((stage, done, total))

    def _run(self, module, scene, output, resolution, photons, seed, threads):
        try:
            cache = module.bake(module.Scene.load(scene), photons=photons, resolution=resolution,
                                seed=seed, threads=threads, output=output, progress=self._progress)
            info = cache.info
            self.stdout_lines.append(f"baked {output}: {info['voxels']} voxels, {info['clusters']} clusters, "
                                     f"{info['photons']} photons")
            self._done = (0, None)
        except _Cancelled:
            self._done = (130, "vdb_bake: interrupted (cancelled)")
        except module.Error as e:
            self._done = (2 if isinstance(e, module.UsageError) else 1, f"vdb_bake: error: {e}")
        except Exception as e:  # an internal failure: still one line
            self._done = (1, f"vdb_bake: error: {e}")

    def _set(self, fraction, status):
        if fraction > self.fraction:
            self.fraction = fraction
            self.fractions.append(fraction)
        self.status = status

    def _parse(self, stage, done, total):
        if stage == "photons" and total:
            lo, hi = _PHOTONS
            pct = int(100 * done / total)
            self._set(lo + (hi - lo) * done / total, f"tracing photons: {pct}%")
        elif total and done == total and stage in _STAGE_END:
            self._set(_STAGE_END[stage], f"{stage} done")
        elif done == total and stage in _STAGE_END:  # a stage without a count has ended
            self._set(_STAGE_END[stage], f"{stage} done")

    def poll(self):
        while True:
            try:
                self._parse(*self._events.get_nowait())
            except queue.Empty:
                break
        if self.returncode is None and self._done is not None:
            self._thread.join()
            while not self._events.empty():
                self._parse(*self._events.get_nowait())
            self.returncode, self.error = self._done
            if self.returncode == 0:
                self._set(1.0, "bake finished")
            elif self.error:
                self.stderr_lines.append(self.error)
        return self.returncode is None

    def cancel(self):
        """Stops the bake at its next progress report (within ~0.1 s) and waits for it."""
        self._cancel.set()
        self._thread.join()
        self.poll()
