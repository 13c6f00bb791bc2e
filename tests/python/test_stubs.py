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


def _doc_signature(obj):
    """(name, default) pairs of the signature line the module's docstring starts with; the
    module binds its arguments with these defaults, taken from the library's option structs."""
    line = obj.__doc__.split("\n", 1)[0]
    call = ast.parse(line.replace("(self, ", "(").replace("(self)", "()"), mode="eval").body
    return [(k.arg, ast.literal_eval(k.value)) for k in call.keywords]


def _stub_signature(node):
    args = [a for a in node.args.args if a.arg != "self"]
    defaults = [None] * (len(args) - len(node.args.defaults)) + list(node.args.defaults)
    return [(a.arg, ast.literal_eval(d) if d is not None else None) for a, d in zip(args, defaults)]


def test_the_stubs_have_the_modules_arguments_and_defaults():
    stub = pathlib.Path(vdb_bake.__file__).with_name("vdb_bake.pyi")
    functions = {}
    for node in ast.parse(stub.read_text()).body:
        if isinstance(node, ast.FunctionDef):
            functions[node.name] = node
        elif isinstance(node, ast.ClassDef):
            for m in node.body:
                if isinstance(m, ast.FunctionDef):
                    functions[f"{node.name}.{m.name}"] = m
    checked = 0
    for name, obj in (("bake", vdb_bake.bake), ("render", vdb_bake.render),
                      ("Scene.load", vdb_bake.Scene.load), ("Scene.from_arrays", vdb_bake.Scene.from_arrays),
                      ("Cache.load", vdb_bake.Cache.load), ("Cache.save", vdb_bake.Cache.save),
                      ("Cache.query", vdb_bake.Cache.query)):
        module = _doc_signature(obj)
        stubbed = _stub_signature(functions[name])
        # A required argument is None in the module's binding (refused by its own check); an
        # empty sequence is () in the stubs and [] in the module.
        stubbed = [(n, list(d) if isinstance(d, tuple) else d) for n, d in stubbed]
        assert [n for n, _ in stubbed] == [n for n, _ in module], name
        for (n, d), (_, m) in zip(stubbed, module):
            assert d == m and type(d) is type(m), f"{name}({n}=...): stub {d!r}, module {m!r}"
        checked += 1
    assert checked == 7
