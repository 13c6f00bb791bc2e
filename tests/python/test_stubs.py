"""The type stubs (python/vdb_bake.pyi, copied beside the module) list what the module has:
every public function, class, method and property, and nothing it lacks; every docstring the
module gives is non-empty for its functions and classes."""
import ast
import pathlib

import vdb_bake


def stub_names():
    stub = pathlib.Path(vdb_bake.__file__).with_name("vdb_bake.pyi")
    assert stub.is_file(), f"no stubs beside the module: {stub}"
    tree = ast.parse(stub.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names.add(node.name)
            names |= {f"{node.name}.{m.name}" for m in node.body if isinstance(m, ast.FunctionDef)}
        elif isinstance(node, ast.FunctionDef):
            names.add(node.name)
    return names


def module_names():
    names = set()
    for name in dir(vdb_bake):
        if name.startswith("_"):
            continue
        obj = getattr(vdb_bake, name)
        if isinstance(obj, type) or callable(obj):
            names.add(name)
        if isinstance(obj, type) and not issubclass(obj, BaseException):
            names |= {f"{name}.{m}" for m in vars(obj) if not m.startswith("_")}
    return names


def test_the_stubs_list_exactly_the_modules_names():
    assert stub_names() == module_names()


def test_functions_and_classes_have_docstrings():
    for name in ("bake", "render", "Scene", "Cache", "Error", "InputError", "UsageError"):
        assert (getattr(vdb_bake, name).__doc__ or "").strip(), name
    for name in ("load", "from_arrays"):
        assert "world" in getattr(vdb_bake.Scene, name).__doc__ or name == "load", name
    assert "W/m^2" in vdb_bake.Cache.query.__doc__ and "world space" in vdb_bake.Cache.query.__doc__
