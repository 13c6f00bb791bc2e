// The scene's meshes with the baked light as glTF 2.0 vertex colours (`.glb`), for game engines
// and viewers that know nothing of OpenVDB.
//
// Pipeline position: scene + lit mesh (export/mesh_light.h) -> **.glb**.
//
// Convention (docs/USER_GUIDE.md, "glTF for engines"): one mesh, one primitive per scene
// material, corners deduplicated into indexed vertices. COLOR_0 (float RGB, linear) is the
// baked diffuse light E/pi of each corner scaled so the brightest non-emitting corner is 1
// (glTF's colours are in [0, 1]; the scale is the asset's extras `vdb_bake_light_scale`, so
// light = COLOR_0 / scale W/(sr m^2)); every material is
// KHR_materials_unlit with the scene material's base colour (factor and PNG/JPEG texture on
// TEXCOORD_0), so an engine that reads unlit materials shows base colour x COLOR_0: the baked
// global illumination, with no light of its own. An emissive material is not unlit (engines
// ignore an unlit material's emission): its emission at COLOR_0's scale is emissiveFactor x
// KHR_materials_emissive_strength. An engine without KHR_materials_unlit falls back to the
// metallic-roughness material the file also holds (base colour x COLOR_0, lit by the engine's
// lights). Glossy, metal and glass lobes
// are view-dependent and not in the export: only the diffuse layer is. The node scales the
// scene's units to metres (glTF's unit); vdb_bake's scene space is Y-up, as glTF's. The
// scene's cameras come along as glTF cameras (so a viewer opens on the same view).
//
// Lightmapped objects (export/lightmap.h: meshes with a second UV set) are not refined: each
// is a node and mesh of its own, named after the object, with one primitive of its triangles
// (POSITION, NORMAL, TEXCOORD_0 = the source's lightmap UVs), no COLOR_0 (loaders multiply it
// in), and a KHR_materials_unlit material whose baseColorTexture (an 8-bit sRGB PNG, linear
// filtering, clamped) is the object's baked shading albedo x E/pi at COLOR_0's scale: an engine
// shows the texture as it is. The albedo is in the texture, at its resolution. The lightmap UVs
// go to TEXCOORD_0, not 1, because Godot 4's importer samples a base colour texture with
// TEXCOORD_0 whatever its texCoord says (docs/USER_GUIDE.md lists the loaders read).
#pragma once

#include <string>
#include <vector>

#include "vdb_bake/export/lightmap.h"
#include "vdb_bake/export/mesh_light.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {

struct GltfExportStats {
    size_t primitives = 0, vertices = 0, triangles = 0, textures = 0;
    uint64_t bytes = 0;
    /// COLOR_0 = light x lightScale (the asset's extras `vdb_bake_light_scale`).
    float lightScale = 1.f;
    size_t clipped = 0;            ///< corners whose colour was clipped to 1 (emitters, mostly)
    size_t lightmaps = 0;          ///< lightmapped objects (one mesh, image and material each)
    size_t lightmapTriangles = 0;  ///< triangles drawn from lightmaps (not in `triangles`)
    size_t clippedTexels = 0;      ///< lightmap texels clipped to 1
    /// Things that did not make it into the file (a texture that is neither PNG nor JPEG).
    std::vector<std::string> warnings;
};

/// Writes @p scene's meshes refined and lit as @p mesh (lightMesh() of the scene's positions and
/// triangles, its parents indices of scene triangles: those not drawn from a lightmap) and the
/// lightmapped objects of @p lightmaps (bakeLightmaps()) to @p path as binary glTF, through
/// @p group (util/atomic_file.h; null: committed at once). Throws InputError naming the file
/// when it cannot be written or a texture cannot be read.
void writeGlb(const Scene& scene, const LitMesh& mesh, const std::vector<Lightmap>& lightmaps,
              const std::string& path, GltfExportStats* stats = nullptr,
              const Interrupter* interrupter = nullptr, OutputGroup* group = nullptr);

/// writeGlb() without lightmaps: every triangle of @p scene in @p mesh.
inline void writeGlb(const Scene& scene, const LitMesh& mesh, const std::string& path,
                     GltfExportStats* stats = nullptr, const Interrupter* interrupter = nullptr,
                     OutputGroup* group = nullptr) {
    writeGlb(scene, mesh, {}, path, stats, interrupter, group);
}

}  // namespace vdb_bake
