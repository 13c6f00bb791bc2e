#!/usr/bin/env python3
"""Checks the library's folder layout (docs/ARCHITECTURE.md): a folder of src/vdb_bake/ includes
only folders before it in the data-flow order, so no folder includes one that includes it back;
the library never includes the CLI; every folder on disk is in the order. Usage: check_layout.py
SOURCE_DIR. Prints each violation and exits 1 when there is one."""
import pathlib
import re
import sys

# Data-flow order: each folder may include the ones before it (and itself).
ORDER = ["util", "scene", "materials", "cache", "voxelize", "photons", "baseline", "vdbio",
         "export", "render", "inspect", "pipeline"]
INCLUDE = re.compile(r'^\s*#\s*include\s+[<"]vdb_bake/([a-z_]+)/', re.M)


def main(root: pathlib.Path) -> int:
    lib = root / "src" / "vdb_bake"
    problems = []
    folders = sorted(p.name for p in lib.iterdir() if p.is_dir())
    for f in folders:
        if f not in ORDER:
            problems.append(f"src/vdb_bake/{f}/ is not in the layout order {ORDER} "
                            "(add it to docs/ARCHITECTURE.md and tests/layout/check_layout.py)")
    for path in sorted(lib.rglob("*")):
        if path.suffix not in (".h", ".cpp") or path.parent == lib:
            continue
        folder = path.relative_to(lib).parts[0]
        if folder not in ORDER:
            continue
        text = path.read_text(encoding="utf-8")
        if re.search(r'#\s*include\s+"(\.\./)*tools/|#\s*include\s+"signals\.h"', text):
            problems.append(f"{path.relative_to(root)} includes the CLI (tools/)")
        for target in sorted(set(INCLUDE.findall(text))):
            if target not in ORDER:
                problems.append(f"{path.relative_to(root)} includes unknown folder {target}/")
            elif ORDER.index(target) > ORDER.index(folder):
                problems.append(f"{path.relative_to(root)}: {folder}/ includes {target}/, which comes "
                                f"after it in the data flow")
    # The Python module (python/) binds the library; like the CLI it is outside it, so it
    # never includes the CLI and the library never includes it.
    for path in sorted((root / "python").glob("*.cpp")):
        if re.search(r'#\s*include\s+"(\.\./)*tools/', path.read_text(encoding="utf-8")):
            problems.append(f"{path.relative_to(root)} includes the CLI (tools/)")
    for path in sorted(lib.rglob("*")):
        if path.suffix in (".h", ".cpp") and re.search(r'#\s*include\s+[<"](\.\./)*python/',
                                                       path.read_text(encoding="utf-8")):
            problems.append(f"{path.relative_to(root)} includes the Python module (python/)")
    # OpenVDB comes through util/openvdb.h, whose explicit instantiation declarations must come
    # before any other OpenVDB header (or the grid types are compiled again in that file).
    # tests/slurm/vdb_grid_compare.cpp reads grids with OpenVDB alone, as an independent client.
    openvdb_first = re.compile(r'#\s*include\s+(<openvdb/|"vdb_bake/util/openvdb\.h")')
    for sub in ("src", "tools", "python", "tests", "bench"):
        for path in sorted((root / sub).rglob("*")):
            if path.suffix not in (".h", ".cpp") or path.name == "vdb_grid_compare.cpp":
                continue
            first = openvdb_first.search(path.read_text(encoding="utf-8"))
            if first and first.group(1) == "<openvdb/" and path.name != "openvdb.h":
                problems.append(f"{path.relative_to(root)} includes <openvdb/...> before "
                                '"vdb_bake/util/openvdb.h"')
    # OpenImageIO is the image module's alone (util/image_codec.h): the library, CLI and Python
    # module do not link it, so a run without images never loads it and the ~260 libraries it
    # brings. Anything else that includes it would not link, or would bring them back.
    oiio = re.compile(r'#\s*include\s+[<"]OpenImageIO/')
    for sub in ("src", "tools", "python"):
        for path in sorted((root / sub).rglob("*")):
            if path.suffix in (".h", ".cpp") and path.name != "image_codec_oiio.cpp" and \
                    oiio.search(path.read_text(encoding="utf-8")):
                problems.append(f"{path.relative_to(root)} includes OpenImageIO; only "
                                "src/vdb_bake/util/image_codec_oiio.cpp (the image module) may")
    # The NanoVDB lookup is compiled by CUDA/HIP code that has neither OpenVDB nor the library:
    # it includes NanoVDB's headers alone (export/nanovdb_lookup.h).
    lookup = lib / "export" / "nanovdb_lookup.h"
    if lookup.exists():
        for inc in re.findall(r'^\s*#\s*include\s+([<"][^>"]+[>"])', lookup.read_text(encoding="utf-8"),
                              re.M):
            if not inc[1:].startswith("nanovdb/"):
                problems.append(f"{lookup.relative_to(root)} includes {inc}; it may include only "
                                "<nanovdb/...> headers")
    for p in problems:
        print("layout:", p)
    print(f"layout: {len(folders)} folders checked, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(pathlib.Path(sys.argv[1])))
