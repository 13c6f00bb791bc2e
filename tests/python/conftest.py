"""Shared fixtures of the Python module's tests (tests/python, run by ctest `python.pytest`):
the source tree, the vdb_bake CLI and the C++ query helper come from the environment ctest
sets (tests/CMakeLists.txt)."""
import os
import pathlib
import re
import subprocess

import pytest

import vdb_bake

SOURCE_DIR = pathlib.Path(os.environ.get("VDB_BAKE_SOURCE_DIR", pathlib.Path(__file__).parents[2]))
CORNELL = SOURCE_DIR / "data" / "cornell" / "cornell.json"


def as_text(b):
    """Bytes as the module reads library text: UTF-8, else Latin-1 (inspect/json_text.h)."""
    try:
        return b.decode("utf-8")
    except UnicodeDecodeError:
        return b.decode("latin-1")


def as_keywords(message):
    """A CLI message with its flags spelled as the module's keywords (--voxel-size -> voxel_size,
    -o -> output): the library's message, which both give, naming options each its own way."""
    message = re.sub(r"(?<![\w-])--([a-z][a-z0-9-]*[a-z0-9])", lambda m: m.group(1).replace("-", "_"), message)
    return re.sub(r"(?<![\w-])-o(?![\w-])", "output", message)


def cli_error(cli, *args):
    """The message the CLI `cli` prints after "vdb_bake: error: " for `args` (it must fail), with
    its flags spelled as keywords (as_keywords): what the module says for the same options."""
    run = subprocess.run([cli, *args], capture_output=True)
    assert run.returncode != 0
    line = as_text(run.stderr).strip().splitlines()[-1]
    assert line.startswith("vdb_bake: error: "), line
    return as_keywords(line[len("vdb_bake: error: "):])


@pytest.fixture(scope="session")
def cornell_scene():
    return vdb_bake.Scene.load(str(CORNELL))


@pytest.fixture(scope="session")
def cornell_bake(cornell_scene):
    """A small Cornell bake with MIP levels, kept for the session."""
    return vdb_bake.bake(cornell_scene, photons=50000, resolution=48, mip_levels=2, seed=3)


@pytest.fixture
def cli():
    exe = os.environ.get("VDB_BAKE_EXE")
    if not exe:
        pytest.fail("VDB_BAKE_EXE is not set (run through ctest: python.pytest)")
    return exe


@pytest.fixture
def query_helper():
    exe = os.environ.get("VDB_BAKE_QUERY_POINTS")
    if not exe:
        pytest.fail("VDB_BAKE_QUERY_POINTS is not set (run through ctest: python.pytest)")
    return exe
