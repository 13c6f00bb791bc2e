#!/usr/bin/env python3
"""vdb_bake's USD stages (tests/export/make_usd_stages.sh) read by Pixar's own USD (PyPI
usd-core, scripts/install-usd.sh): each stage opens, passes the validators usdchecker runs (the
UsdValidation framework: every registered validator but the usdz root-package one, as usdchecker
without --rootPackageOnly; warnings count as failures, as usdchecker --strict), has the scene's
metersPerUnit and upAxis Y, a mesh with the scene's points and triangles and a material bound on
every face, and a volume whose fields' asset paths resolve to the real .vdb, whose fieldNames are
grids of that file (read with Debian's pyopenvdb) and whose fieldDataType matches the grid's type.
The textured stage's texture resolves to its PNG and its sanitized prim names keep the materials'
names (one with a quote, a backslash, a newline, a tab, a non-ASCII letter and a control character) in customData.
The lit stage (refined and lit by vdb_bake export) has the baked-light primvars vdb_bake:light and
displayColor (= albedo x light), face-varying colours. Usage: usd_core_test.py WORK"""
import json
import math
import os
import pathlib
import re
import sys

from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation, UsdVol
import pyopenvdb

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from make_textured_scene import GLTF_MATERIAL  # noqa: E402

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def facts(path):
    """Points and triangles of the scene as vdb_bake export wrote them (its report line)."""
    m = re.search(r"(\d+) points, (\d+) triangles", path.read_text())
    return int(m.group(1)), int(m.group(2))


def validate(stage, name):
    registry = UsdValidation.ValidationRegistry()
    names = [m.name for m in registry.GetAllValidatorMetadata()
             if m.name != "usdUtilsValidators:RootPackageValidator"]
    validators = registry.GetOrLoadValidatorsByName(names)
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    for e in errors:
        print(f"{name}: validation: {e.GetErrorAsString()}")
    check(not [e for e in errors if e.GetType() in (UsdValidation.ValidationErrorType.Error,
                                                    UsdValidation.ValidationErrorType.Warn)],
          f"{name}: {len(errors)} validation errors or warnings ({len(validators)} validators)")
    return len(validators)


def check_stage(usda, vdb, meters_per_unit, fact_file, color_grid):
    name = usda.name
    stage = Usd.Stage.Open(str(usda))
    check(stage is not None, f"{name}: opens")
    nvalidators = validate(stage, name)
    check(abs(UsdGeom.GetStageMetersPerUnit(stage) - meters_per_unit) < 1e-12,
          f"{name}: metersPerUnit {UsdGeom.GetStageMetersPerUnit(stage)}")
    check(UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y, f"{name}: upAxis Y")
    check(stage.GetDefaultPrim().GetPath() == Sdf.Path("/World"), f"{name}: defaultPrim /World")

    # The mesh: the scene's points and triangles, every face bound to a UsdPreviewSurface.
    points, triangles = facts(fact_file)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Scene"))
    check(bool(mesh), f"{name}: /World/Scene is a Mesh")
    check(len(mesh.GetPointsAttr().Get()) == points,
          f"{name}: {len(mesh.GetPointsAttr().Get())} points, the scene has {points}")
    counts = mesh.GetFaceVertexCountsAttr().Get()
    check(len(counts) == triangles and set(counts) == {3},
          f"{name}: {len(counts)} faces of 3, the scene has {triangles} triangles")
    check(mesh.GetOrientationAttr().Get() == UsdGeom.Tokens.rightHanded, f"{name}: rightHanded")
    check(mesh.GetSubdivisionSchemeAttr().Get() == UsdGeom.Tokens.none, f"{name}: no subdivision")
    subsets = UsdGeom.Subset.GetGeomSubsets(mesh, UsdGeom.Tokens.face, "materialBind")
    if subsets:
        valid, why = UsdGeom.Subset.ValidateSubsets(subsets, len(counts), UsdGeom.Tokens.partition)
        check(valid, f"{name}: subsets are a partition of the faces ({why})")
    bound = subsets or [mesh]
    for b in bound:
        material, _ = UsdShade.MaterialBindingAPI(b.GetPrim()).ComputeBoundMaterial()
        check(bool(material), f"{name}: {b.GetPath()} has a bound material")
        if material:
            shader = material.ComputeSurfaceSource()[0]
            check(shader and shader.GetIdAttr().Get() == "UsdPreviewSurface",
                  f"{name}: {material.GetPath()} is a UsdPreviewSurface")

    # The volume: each field's file is the bake, its grid is in it with the type it says.
    grids = {g.name: g.valueTypeName for g in pyopenvdb.readAllGridMetadata(str(vdb))}
    volume = UsdVol.Volume(stage.GetPrimAtPath("/World/Bake"))
    check(bool(volume), f"{name}: /World/Bake is a Volume")
    fields = volume.GetFieldPaths()
    field_names = set()
    for rel_name, path in fields.items():
        asset = UsdVol.OpenVDBAsset(stage.GetPrimAtPath(path))
        check(bool(asset), f"{name}: {path} is an OpenVDBAsset")
        file_path = asset.GetFilePathAttr().Get()
        resolved = Sdf.ComputeAssetPathRelativeToLayer(stage.GetRootLayer(), file_path.path)
        check(os.path.realpath(resolved) == os.path.realpath(vdb),
              f"{name}: {path} filePath {file_path.path} -> {resolved}, not {vdb}")
        check(file_path.resolvedPath and os.path.samefile(file_path.resolvedPath, vdb),
              f"{name}: the resolver finds {file_path.path} ({file_path.resolvedPath!r})")
        grid = asset.GetFieldNameAttr().Get()
        field_names.add(grid)
        check(grid in grids, f"{name}: fieldName {grid} is a grid of {vdb.name} ({sorted(grids)})")
        want = {"float": "float", "vec3s": "float3"}.get(grids.get(grid))
        check(asset.GetFieldDataTypeAttr().Get() == want,
              f"{name}: {grid}: fieldDataType {asset.GetFieldDataTypeAttr().Get()}, grid type "
              f"{grids.get(grid)}")
        if want == "float3":
            check(asset.GetVectorDataRoleHintAttr().Get() == "Color", f"{name}: {grid} is a colour")
    check(field_names == {"density", "emission", color_grid},
          f"{name}: fields {sorted(field_names)}")
    print(f"{name}: {points} points, {triangles} triangles, {len(bound)} bound prims, fields "
          f"{sorted(field_names)}; {nvalidators} validators")
    return stage


def check_lit(usda, fact_file):
    """The baked-light primvars of a refined, lit stage: vdb_bake:light and
    displayColor, face-varying colours; displayColor is the face's material albedo x light."""
    name = usda.name
    stage = Usd.Stage.Open(str(usda))
    validate(stage, name)
    _, triangles = facts(fact_file)
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/Scene"))
    primvars = UsdGeom.PrimvarsAPI(mesh)
    light = primvars.GetPrimvar("vdb_bake:light")
    color = primvars.GetPrimvar("displayColor")
    for pv in (light, color):
        check(pv and pv.GetInterpolation() == UsdGeom.Tokens.faceVarying and
              pv.GetTypeName() == Sdf.ValueTypeNames.Color3fArray and
              len(pv.Get()) == 3 * triangles,
              f"{name}: {pv.GetName() if pv else '?'} is color3f[] faceVarying, 3 per triangle")
    if not (light and color):
        return
    values, colors = light.Get(), color.Get()
    # The real baked light of the bake (vdb_bake export): finite, >= 0, lit somewhere; Blender's
    # test compares what it imports with these values.
    flat = [c for v in values for c in v]
    check(all(math.isfinite(c) and c >= 0.0 for c in flat), f"{name}: light finite and >= 0")
    check(max(flat) > 0.0, f"{name}: some corner is lit")
    (usda.parent / "light_values.json").write_text(json.dumps([list(v) for v in values]))
    worst = 0.0
    for subset in UsdGeom.Subset.GetGeomSubsets(mesh, UsdGeom.Tokens.face, "materialBind"):
        material, _ = UsdShade.MaterialBindingAPI(subset.GetPrim()).ComputeBoundMaterial()
        albedo = material.ComputeSurfaceSource()[0].GetInput("diffuseColor").Get()
        for f in subset.GetIndicesAttr().Get():
            for i in range(3 * f, 3 * f + 3):
                worst = max(worst, max(abs(c - a * l) for c, a, l in
                                       zip(colors[i], albedo, values[i])))
    check(worst < 1e-6, f"{name}: displayColor differs from albedo x light by {worst}")
    print(f"{name}: vdb_bake:light and displayColor, {len(values)} corners")


def main(work):
    stage = check_stage(work / "cornell.usda", work / "cornell.vdb", 0.001,
                        work / "cornell.facts", "color")
    light = UsdShade.Material(stage.GetPrimAtPath("/World/Looks/light"))
    shader = light.ComputeSurfaceSource()[0]
    check(tuple(shader.GetInput("emissiveColor").Get()) == (17, 12, 4),
          "cornell: the light's emissiveColor is its Ke")
    check_lit(work / "lit" / "cornell_lit.usda", work / "lit" / "cornell_lit.facts")
    check_stage(work / "stages" / "cornell_houdini.usda", work / "bakes" / "cornell_houdini.vdb",
                0.001, work / "cornell_houdini.facts", "Cd")

    textured = work / "textured"
    stage = check_stage(textured / "textured.usda", textured / "textured.vdb", 1.0,
                        work / "textured.facts", "color")
    looks = stage.GetPrimAtPath("/World/Looks")
    names = {}
    for prim in looks.GetChildren():
        check(Sdf.Path.IsValidIdentifier(prim.GetName()), f"textured: {prim.GetName()} identifier")
        names[prim.GetCustomDataByKey("vdb_bake:name")] = prim.GetName()
    check(names == {"wood grain": "wood_grain", "1st coat/paint": "_1st_coat_paint",
                    "wood_grain": "wood_grain_2", GLTF_MATERIAL: "odd__name_____m__t_"},
          f"textured: material prims {names}")
    texture = UsdShade.Shader(stage.GetPrimAtPath("/World/Looks/wood_grain/BaseColor"))
    check(texture and texture.GetIdAttr().Get() == "UsdUVTexture", "textured: a UsdUVTexture")
    file_path = texture.GetInput("file").Get()
    check(file_path.path == "./tex dir/wood grain.png", f"textured: texture path {file_path.path}")
    check(file_path.resolvedPath and
          os.path.samefile(file_path.resolvedPath, textured / "tex dir" / "wood grain.png"),
          f"textured: the texture resolves ({file_path.resolvedPath!r})")
    surface = UsdShade.Material(stage.GetPrimAtPath("/World/Looks/wood_grain"))
    diffuse = surface.ComputeSurfaceSource()[0].GetInput("diffuseColor")
    source = diffuse.GetConnectedSources()[0]
    check(source and source[0].source.GetPath() == texture.GetPath(),
          "textured: diffuseColor reads the texture")
    st = UsdGeom.PrimvarsAPI(stage.GetPrimAtPath("/World/Scene")).GetPrimvar("st")
    _, triangles = facts(work / "textured.facts")
    check(st and st.GetInterpolation() == UsdGeom.Tokens.faceVarying and
          len(st.Get()) == 3 * triangles, "textured: primvars:st faceVarying, 3 per triangle")
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    print("usd_core_test: all checks passed (USD %s)" % ".".join(map(str, Usd.GetVersion())))
    return 0


if __name__ == "__main__":
    sys.exit(main(pathlib.Path(sys.argv[1])))
