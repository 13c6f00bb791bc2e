// USD export: a bake and its scene as one USD stage (ASCII `.usda`) that Houdini Solaris,
// Omniverse, usdview and Blender open: the scene's triangles as a UsdGeomMesh with a
// UsdPreviewSurface material per scene material it uses, and the bake's display grids (`density`,
// `emission`, `color`/`Cd`, docs/CACHE_FORMAT.md) as a UsdVolVolume whose OpenVDBAsset fields
// point at the `.vdb` itself (nothing is copied: the stage references the bake).
//
// Pipeline position: scene + bake file (vdbio) -> **USD stage** (export/). An exporter converts;
// it holds no lighting rule: the baked light it may carry on the mesh (UsdMeshArrays::cornerLight)
// comes from the caller (export/mesh_light.h), the volume is the bake's own grids.
//
// The stage is written as text by this file's own writer: Debian 12 packages no USD C++ library
// (PyPI's usd-core, which the tests use to read and check the stage, has Python bindings only).
// The layout, in the scene's units (metersPerUnit from the scene, upAxis "Y": vdb_bake's scene
// space is Y-up, as glTF and the JSON scenes are):
//
//   /World                         Xform, the defaultPrim
//     /World/Looks/<material>      per material a triangle uses (an importer's unused default
//                                  material is left out): Material + Shader "PreviewSurface":
//                                  diffuseColor (albedo), emissiveColor (emission, W/(sr m^2));
//                                  a base-colour texture as Shader "BaseColor" (UsdUVTexture,
//                                  `scale` = the albedo factor) reading primvar `st`
//     /World/Scene                 Mesh: every triangle of the input, one point per input
//                                  position; faceVarying normals (the geometric normal: vdb_bake
//                                  shades flat); primvars:st (faceVarying) when UVs are given;
//                                  with baked light, primvars:vdb_bake:light and displayColor
//                                  (faceVarying); one GeomSubset per material used
//                                  (familyName materialBind, a partition) when more than one is
//     /World/Bake                  Volume with a field:<grid> relationship per display grid
//       /World/Bake/<grid>         OpenVDBAsset: filePath, fieldName, fieldDataType
//
// Asset paths (the .vdb, textures) are written relative to the .usda's folder ("./x.vdb",
// "../bakes/x.vdb"), both paths taken with symbolic links resolved; absolute only when no
// relative path exists (another root: never on Linux). Prim names are USD identifiers: a
// material's name is sanitized (usdPrimName) and made unique by a suffix, deterministically;
// its own name is kept in the prim's customData (vdb_bake:name).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

/// A read-only view of @p size consecutive T owned by the caller (C++17 has no std::span).
template <typename T>
struct ArrayView {
    const T* data = nullptr;
    size_t size = 0;
    ArrayView() = default;
    ArrayView(const T* d, size_t n) : data(d), size(n) {}
    ArrayView(const std::vector<T>& v) : data(v.data()), size(v.size()) {}  // NOLINT: implicit
    bool empty() const { return size == 0; }
    const T& operator[](size_t i) const { return data[i]; }
};

/// The triangle mesh a stage holds, as views of the caller's arrays (they must outlive the
/// call): the scene's own mesh (usdMeshOfScene) or a refined one (export/mesh_light.h's LitMesh,
/// its per-corner light and the UVs interpolated onto it).
struct UsdMeshArrays {
    ArrayView<glm::vec3> positions;                ///< world space, scene units
    ArrayView<std::array<uint32_t, 3>> triangles;  ///< indices into positions, CCW = front
    ArrayView<uint32_t> triangleMaterial;          ///< per triangle, index into the materials
    /// Empty, or 3 per triangle (corner k of triangle t at 3t + k): texture coordinates (u, v;
    /// v up, as Scene::triangleUV). NaN (a triangle whose mesh has none) is written as 0.
    ArrayView<glm::vec2> cornerUV;
    /// Empty, or 3 per triangle: the baked diffuse light E/pi, W/(sr m^2), linear RGB, written
    /// as primvars:vdb_bake:light, and times the albedo as primvars:displayColor.
    ArrayView<glm::vec3> cornerLight;
    /// Empty, or 3 per triangle: the albedo displayColor multiplies the light by (a textured
    /// material's texel there); empty: each triangle's material albedo (its factor).
    ArrayView<glm::vec3> cornerAlbedo;
};

/// @p scene's own mesh: positions, triangles, triangleMaterial, triangleUV; no light.
UsdMeshArrays usdMeshOfScene(const Scene& scene);

/// A volume field: one grid of the .vdb.
struct UsdVolumeField {
    std::string gridName;  ///< the grid in the file: the field's fieldName
    bool vector = false;   ///< a vec3s grid (fieldDataType float3), else float
    /// For a vector grid, the vectorDataRoleHint ("Color" for emission and colour).
    std::string roleHint;
};

/// The bake file a stage's volume references.
struct UsdVolumeSource {
    std::string vdbPath;                 ///< the .vdb as the caller names it
    std::vector<UsdVolumeField> fields;  ///< in the order written
};

/// The display grids of bake @p vdbPath, read from its metadata (the file is opened through
/// CheckedVdbFile; no tree is read): `density`, metadata emission_grid's grid and color_grid's
/// (`color`, or `Cd` with --grid-style houdini), each checked to be in the file with the type
/// it should have. Throws InputError naming the file when it is not a readable VDB, when it has
/// no display grids (a kd-tree photon map, a shard), or when a named grid is missing.
UsdVolumeSource usdVolumeOfBake(const std::string& vdbPath);

struct UsdExportOptions {
    double metersPerUnit = 1.0;  ///< the stage's metersPerUnit (Scene::metersPerUnit)
    /// The scene file, for the stage's doc string only (may be empty).
    std::string sceneFile;
};

struct UsdExportStats {
    size_t points = 0, triangles = 0;
    size_t materials = 0;  ///< Material prims written (one per material a triangle uses)
    size_t subsets = 0;    ///< GeomSubsets (0 when every triangle has one material)
    size_t textures = 0;   ///< UsdUVTexture shaders
    size_t fields = 0;     ///< OpenVDBAsset prims
    uint64_t bytes = 0;    ///< size of the .usda
    /// One line per thing that did not translate (an embedded texture, an emission texture),
    /// naming the material: the caller reports them as warnings.
    std::vector<std::string> notes;
};

/// Writes the stage of @p mesh with @p materials and the volume @p volume to @p usdaPath
/// atomically (util/atomic_file.h: nothing appears under the name on failure; with @p group
/// the commit is the group's). Throws UsageError for inconsistent arrays (a triangle index or a
/// material index out of range, a per-corner array not 3 per triangle, a value not finite) and
/// for a path that cannot be written as a USD asset path (a control character, "@@@", bytes
/// that are not UTF-8), InputError "@p usdaPath: ..." when the file cannot be written,
/// Interrupted when @p interrupter fires.
UsdExportStats writeUsdStage(const std::string& usdaPath, const UsdMeshArrays& mesh,
                             const std::vector<Material>& materials, const UsdVolumeSource& volume,
                             const UsdExportOptions& options,
                             const Interrupter* interrupter = nullptr,
                             OutputGroup* group = nullptr);

/// @p name as a USD prim name (an identifier, [A-Za-z_][A-Za-z0-9_]*): every other byte becomes
/// '_', a leading digit gets a '_' before it, an empty name is "_".
std::string usdPrimName(const std::string& name);

/// Prim names for @p names in order: usdPrimName of each, a name already taken (by an earlier
/// one, or in @p reserved) getting "_2", "_3", ... The same input gives the same names.
std::vector<std::string> uniqueUsdPrimNames(const std::vector<std::string>& names,
                                            const std::vector<std::string>& reserved = {});

/// @p text as a USD string literal, quotes included: backslash, quote and control characters
/// escaped (\\, \", \n, \t, \r, \xHH), bytes that are not UTF-8 as \xHH.
std::string usdQuotedString(const std::string& text);

/// @p assetPath as a USD asset path literal: @path@, or @@@path@@@ when it holds an '@'. Throws
/// UsageError naming @p what for a control character, "@@@" or bytes that are not UTF-8.
std::string usdAssetLiteral(const std::string& assetPath, const std::string& what);

/// @p target as an asset path relative to the folder of @p usdaPath ("./x.vdb", "../x.vdb"),
/// both taken absolute with symbolic links resolved; absolute when no relative path exists.
std::string usdRelativeAssetPath(const std::string& target, const std::string& usdaPath);

}  // namespace vdb_bake
