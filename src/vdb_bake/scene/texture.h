// Base-colour textures: the albedo at a surface point of a textured material, read through
// OpenImageIO's TextureSystem.
//
// Part of the scene stage; used where the albedo of a hit is needed (photon bounces, the
// renderer's primary and gather hits, path bounces, the display grids' albedo). The cache stays
// irradiance, so a texture sharpens the image without a finer cache.
//
// Colour: integer images (8/16-bit PNG, JPEG, TIFF) are sRGB-encoded (glTF says so for
// baseColorTexture; it is the convention for MTL map_Kd too) and decoded with the sRGB formula;
// floating-point images (EXR, HDR, float TIFF) are linear. Lookups take the closest texel (no
// filtering in the encoded space; the renderer's samples per pixel filter in linear space), so
// a lookup is a pure function of (material, uv): identical at any thread count. The channels
// beyond RGB (alpha) are ignored; a grey image is grey in R, G and B.
//
// UVs: Scene::triangleUV is in the OpenGL/OBJ convention (v up; Assimp turns glTF's v-down
// into it); the image's first row is its top, so t = 1 - v.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Most memory OIIO's texture cache holds (its ImageCache "max_memory_MB"), MiB. Untiled images
/// are read in 64x64 tiles ("autotile"), so the cache stays within this however large the
/// textures are.
inline constexpr int kTextureCacheMB = 256;

/// A texture read from the image file @p file (repeat wrap): checks that it exists and hashes
/// its bytes (TextureRef::contentHash). Throws InputError "<where>missing texture file <file>".
TextureRef textureFile(const std::string& file, const std::string& where);

/// sRGB-encoded value in [0, 1] to linear (IEC 61966-2-1).
float srgbToLinear(float c);

/// The opened textures of a scene. Thread-safe: any number of threads may look up at once.
class SceneTextures {
public:
    /// Opens the texture of every textured material of @p scene and reads all its pixels once
    /// (their mean, and so a corrupt or truncated file fails here, not mid-bake). Throws
    /// InputError naming the texture file.
    explicit SceneTextures(const Scene& scene);
    ~SceneTextures();
    SceneTextures(const SceneTextures&) = delete;
    SceneTextures& operator=(const SceneTextures&) = delete;

    /// Linear RGB texel of material @p material's texture at (s, t): OIIO's convention, s to
    /// the right and t down the image, [0, 1] across it, wrapped as the material says.
    glm::vec3 lookup(uint32_t material, float s, float t) const;
    /// Mean of the texture's linear texels (every pixel weighs the same).
    glm::vec3 mean(uint32_t material) const;
    /// Bytes the textures' pixels take decoded (width x height x channels x bytes per channel,
    /// each image once), before the cache's bound.
    size_t decodedBytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Opens @p scene's textures into scene.textures, or drops the UVs when no material is
/// textured (untextured scenes keep no UV memory). Throws InputError naming the file when a
/// textured triangle's mesh has no UVs, or a texture cannot be read.
void openSceneTextures(Scene& scene);

/// Albedo of a textured triangle at Embree's barycentric (u, v): Material::albedo x texel.
glm::vec3 texturedAlbedo(const Scene& scene, uint32_t tri, float u, float v);

/// Albedo of triangle @p tri at barycentric (u, v) (Hit::u, Hit::v). Untextured materials
/// return Material::albedo itself (no texture code on their path).
inline glm::vec3 surfaceAlbedo(const Scene& scene, uint32_t tri, float u, float v) {
    const Material& m = scene.materials[scene.triangleMaterial[tri]];
    if (!m.isTextured()) return m.albedo;
    return texturedAlbedo(scene, tri, u, v);
}

/// Mean albedo of material @p material: Material::albedo, times the texture's mean when
/// textured (the display grids' albedo).
glm::vec3 meanAlbedo(const Scene& scene, uint32_t material);

}  // namespace vdb_bake
