// Lightmaps: the baked light drawn into a texture over each object's own lightmap UVs
// (Scene::triangleLightmapUV, a glTF mesh's TEXCOORD_1), for the glTF export
// (export/gltf_export.h): a mesh laid out for a lightmap keeps its triangles and gets the light
// at texel resolution instead of refined vertex colours (export/mesh_light.h).
//
// Pipeline position: scene + bake in memory (an IrradianceSource) -> **lightmaps** -> the glTF
// exporter.
//
// Each texel whose centre lies in a triangle of the object's UV layout (a chart) gets the
// diffuse light E/pi at the triangle's point there (W/(sr m^2), looked up as mesh_light.h looks
// up a corner: on the side lightMesh picks, moved a hundredth of a voxel towards the triangle's
// centroid) and the albedo there (the material's base colour x its texture at the point's base
// UVs, scene/texture.h): the texel holds their product, the "baked shading" (what the surface
// shows). Texels outside the charts within `padding` texels of one (8-connected steps) take the
// nearest chart texel's triangle, at their own centre clamped into it, so a renderer's bilinear
// filter and mipmaps at a chart's edge read light of that surface, not black. Emissive
// materials' triangles are not drawn (they keep vertex colours: their emission is not in a
// [0, 1] texture). Row 0 is the image's top, v = 1 (Scene UVs are v-up).
//
// Size: `size` texels per side when given; else the object's texels are about half a voxel on the
// surface (the bake holds no finer detail): sqrt(world area / UV area) / (voxel / 2) per side,
// rounded up to a multiple of 4 and clamped to [16, 2048].
//
// Refused (InputError naming the scene file, the object and --no-lightmap): a lightmap UV that is
// not finite or lies outside [0, 1] (by more than 1e-3), an object whose lightmap UVs cover no
// area, and charts that overlap: more than 1 % of an object's chart texels lie strictly inside
// two of its triangles (two surfaces would share those texels' light; a packer's float slivers
// stay far below that).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

struct LightmapOptions {
    static constexpr int kMinSize = 4, kMaxSize = 8192;
    static constexpr int kMinAutoSize = 16, kMaxAutoSize = 2048;
    static constexpr int kDefaultPadding = 4;
    std::optional<int> size;  ///< texels per side of every lightmap; unset: from the voxel size
    int padding = kDefaultPadding;  ///< texels filled around each chart, >= 0
};

/// Throws UsageError naming --lightmap-size for a size outside [kMinSize, kMaxSize], or a
/// negative padding.
void validate(const LightmapOptions& options);

struct Lightmap {
    uint32_t object = 0;              ///< index into Scene::lightmapObjects
    std::string name;                 ///< the object's
    int size = 0;                     ///< texels per side (width = height)
    std::vector<uint32_t> triangles;  ///< the scene triangles drawn, in scene order
    /// Per triangle: 1 when its light is read on its back side (as LitMesh::backSide).
    std::vector<uint8_t> backSide;
    /// Per texel, row by row from the top: albedo x E/pi, linear RGB, W/(sr m^2); 0 outside the
    /// charts and their padding.
    std::vector<glm::vec3> shading;
    /// Per texel: 0 empty, 1 in a chart, 2 padding.
    std::vector<uint8_t> coverage;
    float brightestLight = 0.f;  ///< largest channel of E/pi over the chart texels
};

struct LightmapStats {
    size_t objects = 0, triangles = 0;
    size_t texels = 0, chartTexels = 0, paddingTexels = 0;
    size_t overlappedTexels = 0;  ///< chart texels strictly inside two triangles (first kept)
    size_t lookups = 0;
    int largestSize = 0;
    size_t sizeCapped = 0;  ///< objects whose automatic size stopped at kMaxAutoSize
};

/// True when triangle @p tri of @p scene is drawn into a lightmap: it belongs to a lightmap
/// object and its material does not emit.
bool isLightmapped(const Scene& scene, size_t tri);

/// The lightmap of every object of @p scene with lightmapped triangles (isLightmapped), in object
/// order, lit from @p source (a bake of the scene); @p voxelSize is the bake's (world units).
/// Deterministic (any thread count). Throws InputError as the top of this file says,
/// Interrupted when @p interrupter fires.
std::vector<Lightmap> bakeLightmaps(const Scene& scene, const IrradianceSource& source,
                                    float voxelSize, const LightmapOptions& options,
                                    LightmapStats* stats = nullptr,
                                    const Interrupter* interrupter = nullptr);

}  // namespace vdb_bake
