// Material textures: the albedo at a surface point of a textured material (base colour), its
// metallic and roughness (glTF's metallicRoughnessTexture) and its emitted radiance (glTF's
// emissiveTexture, MTL map_Ke), the images read through OpenImageIO (util/image_codec.h).
//
// Part of the scene stage; used where the albedo of a hit is needed (photon bounces, the
// renderer's primary and gather hits, path bounces, the display grids' albedo). The cache stays
// irradiance, so a texture sharpens the image without a finer cache.
//
// Colour: integer images (8/16-bit PNG, JPEG, TIFF) are sRGB-encoded (glTF says so for
// baseColorTexture and emissiveTexture; it is the convention for MTL map_Kd too) and decoded with
// the sRGB formula;
// floating-point images (EXR, HDR, float TIFF) are linear. Lookups take the closest texel (no
// filtering in the encoded space; the renderer's samples per pixel filter in linear space), so
// a lookup is a pure function of (material, uv): identical at any thread count. The channels
// beyond RGB (alpha) are ignored; a grey image is grey in R, G and B. A metallic-roughness map is
// data, linear in every image type (glTF says so): an 8-bit 128 is 128/255, never sRGB-decoded;
// roughness is the material's roughness x G, metallic its metallic x B (R, glTF's occlusion, is
// not read). A file used both ways is decoded once; the lookup applies the sRGB decode by slot.
//
// Memory: each image is decoded whole into memory once, in its own channel type (8-bit, 16-bit,
// half or float; other types as float), RGB or grey only, and looked up there: OIIO's
// TextureSystem reads 64x64 tiles through a 256 MiB cache, so an untiled image larger than the
// cache re-reads its scanlines for nearly every photon (111 s for a bake that takes 0.3 s
// untextured).
// A lookup gives bit for bit the texel OIIO's TextureSystem gives with closest filtering and no
// MIP-mapping (tests/scene/texture_test.cpp compares the two). The decoded size is known from
// the image headers before any pixel is read (readTextureHeaders), so a --memory-limit is
// checked first (pipeline/memory_estimate.h, textureDecodeBytes).
//
// Texel values: a float image's texels must be finite and >= 0, and the material's albedo
// factor times the largest texel must not exceed 1 in any channel (the rule for a material's
// albedo, import.h validateMaterial); otherwise the load fails naming the file, the texel and its
// value. Likewise a metallic-roughness map's G x roughness and B x metallic must be in [0, 1]
// (the message names the largest texel), and an emission map's largest texel x the emission factor
// must not exceed kMaxEmission. An integer image's texels are in [0, 1] by construction.
//
// A Lambert material's metallic-roughness map is not decoded: its metallic factor is 0, so the
// map cannot give it a metal lobe, and its roughness does not matter (Material::isLambert).
//
// UVs: Scene::triangleUV is in the OpenGL/OBJ convention (v up; Assimp turns glTF's v-down
// into it); the image's first row is its top, so t = 1 - v.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/ext/vector_int2.hpp>
#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// A texture read from the image file @p file (repeat wrap): checks that it exists and hashes
/// its bytes (TextureRef::contentHash). Throws InputError "<where>missing texture file <file>".
TextureRef textureFile(const std::string& file, const std::string& where);

/// sRGB-encoded value in [0, 1] to linear (IEC 61966-2-1).
float srgbToLinear(float c);

/// Which of a material's textures.
enum class TextureSlot : uint8_t {
    BaseColour,         ///< Material::albedoTexture: sRGB for integer images
    MetallicRoughness,  ///< Material::metallicRoughnessTexture: linear data
    Emission,           ///< Material::emissionTexture: sRGB for integer images
};

/// What an image's header says, read before any pixel is decoded (readTextureHeaders).
struct TextureHeader {
    std::string file;             ///< TextureRef::file
    int width = 0, height = 0;    ///< the data window
    int channels = 0;             ///< channels in the file
    int keptChannels = 0;         ///< channels kept in memory: 3 (RGB) or 1 (grey)
    size_t keptChannelBytes = 0;  ///< bytes per kept channel value (1, 2 or 4)
    size_t fileChannelBytes = 0;  ///< bytes per channel value in the file
    bool readsWhole = false;  ///< the reader holds the whole image while decoding (interlaced PNG)

    /// Bytes the decoded image is kept in: width x height x keptChannels x keptChannelBytes.
    uint64_t keptBytes() const;
    /// Bytes of one row of all the file's channels.
    uint64_t fileRowBytes() const;
};

/// The headers of the distinct texture files @p scene's materials read (base colour, then
/// metallic-roughness of each), in material order. Reads only the headers. Throws InputError naming
/// the file for an image that cannot be opened or is not a 2D image.
std::vector<TextureHeader> readTextureHeaders(const Scene& scene);

/// Called with the textures' headers before their pixels are decoded; may throw (the job's
/// memory budget).
using TextureBudgetCheck = std::function<void(const std::vector<TextureHeader>&)>;

/// The opened textures of a scene. Thread-safe: any number of threads may look up at once.
class SceneTextures {
public:
    /// Decodes the textures every material of @p scene reads into memory (each file once)
    /// and checks its texels (see above), after @p beforeDecoding has seen the headers. Throws
    /// InputError naming the texture file (a corrupt or truncated file fails here, not mid-bake).
    explicit SceneTextures(const Scene& scene, const TextureBudgetCheck& beforeDecoding = {});
    ~SceneTextures();
    SceneTextures(const SceneTextures&) = delete;
    SceneTextures& operator=(const SceneTextures&) = delete;

    /// Linear RGB texel of material @p material's texture at (s, t): OIIO's convention, s to
    /// the right and t down the image, [0, 1] across it, wrapped as the material says.
    glm::vec3 lookup(uint32_t material, float s, float t) const;
    /// Texel of material @p material's texture @p slot at (s, t), as lookup(material, s, t): the
    /// base colour linear RGB, a metallic-roughness map's values as stored (not sRGB-decoded).
    glm::vec3 lookup(uint32_t material, TextureSlot slot, float s, float t) const;
    /// Width and height of material @p material's texture @p slot, texels.
    glm::ivec2 size(uint32_t material, TextureSlot slot) const;
    /// Mean of the texture's linear texels (every pixel weighs the same).
    glm::vec3 mean(uint32_t material) const;
    /// Bytes the decoded textures are kept in (TextureHeader::keptBytes of each image once).
    size_t decodedBytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Opens @p scene's textures into scene.textures, or drops the UVs when no material reads a
/// texture (Material::readsUVs) (untextured scenes keep no UV memory). Throws InputError naming the
/// file when a textured triangle's mesh has no UVs, or a texture cannot be read or has texels out
/// of range;
/// @p beforeDecoding as SceneTextures.
void openSceneTextures(Scene& scene, const TextureBudgetCheck& beforeDecoding = {});

/// Albedo of a textured triangle at Embree's barycentric (u, v): Material::albedo x texel.
glm::vec3 texturedAlbedo(const Scene& scene, uint32_t tri, float u, float v);

/// Albedo of triangle @p tri at barycentric (u, v) (Hit::u, Hit::v). Untextured materials
/// return Material::albedo itself (no texture code on their path).
inline glm::vec3 surfaceAlbedo(const Scene& scene, uint32_t tri, float u, float v) {
    const Material& m = scene.materials[scene.triangleMaterial[tri]];
    if (!m.isTextured()) return m.albedo;
    return texturedAlbedo(scene, tri, u, v);
}

/// (metallic, roughness) of a triangle whose material has a metallic-roughness map, at Embree's
/// barycentric (u, v): the material's factors x the map's B and G.
glm::vec2 texturedMetallicRoughness(const Scene& scene, uint32_t tri, float u, float v);

/// (metallic, roughness) of triangle @p tri at barycentric (u, v), what Bsdf's per-point
/// constructor takes. Materials without a map (Material::hasMetallicRoughnessMap) return their
/// factors (no texture code on their path).
inline glm::vec2 surfaceMetallicRoughness(const Scene& scene, uint32_t tri, float u, float v) {
    const Material& m = scene.materials[scene.triangleMaterial[tri]];
    if (!m.hasMetallicRoughnessMap()) return {m.metallic, m.roughness};
    return texturedMetallicRoughness(scene, tri, u, v);
}

/// Emitted radiance of a triangle whose material has an emission map (Material::hasEmissionMap)
/// at Embree's barycentric (u, v): Material::emission x the texel (sRGB-decoded for integer
/// images).
glm::vec3 texturedEmission(const Scene& scene, uint32_t tri, float u, float v);

/// Emitted radiance of triangle @p tri (front face) at barycentric (u, v). Materials without an
/// emission map return Material::emission itself (no texture code on their path).
inline glm::vec3 surfaceEmission(const Scene& scene, uint32_t tri, float u, float v) {
    const Material& m = scene.materials[scene.triangleMaterial[tri]];
    if (!m.hasEmissionMap()) return m.emission;
    return texturedEmission(scene, tri, u, v);
}

/// Mean emitted radiance over triangle @p tri: Material::emission without an emission map; with
/// one, the mean of texturedEmission at the centroids of the cells of a regular subdivision of
/// the triangle (about four per texel the triangle covers, 16 to 4096 of them; deterministic).
/// An area light's power is pi x this x its area (LightSet): it decides how often the light is
/// chosen, while each photon and light sample carries the emission at its own point, so the
/// estimate's error changes noise, not the mean. A triangle whose points all read black is no
/// light (a texel smaller than a cell may be missed: it is still seen, but casts no light).
glm::vec3 meanTriangleEmission(const Scene& scene, uint32_t tri);

/// Mean albedo of material @p material: Material::albedo, times the texture's mean when
/// textured (the display grids' albedo).
glm::vec3 meanAlbedo(const Scene& scene, uint32_t material);

}  // namespace vdb_bake
