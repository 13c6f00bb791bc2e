// Scene import: triangle meshes through Assimp (OBJ+MTL, PLY, glTF 2.0) and vdb_bake's JSON
// scene files (meshes with transforms and material overrides, point lights, cameras).
//
// First stage of the pipeline. OBJ `Kd` / glTF `baseColorFactor` is the albedo (x map_Kd /
// baseColorTexture); OBJ `Ke` / glTF `emissiveFactor` (x KHR_materials_emissive_strength, x map_Ke
// / emissiveTexture) is emitted radiance; the surface model's parameters as docs/SCENE_FORMAT.md
// says. Every imported vertex is checked (finite, bounded) and zero-area triangles are dropped and
// counted in Scene::skippedDegenerate. Errors are InputError naming the file.
#pragma once

#include <string>

#include <glm/mat4x4.hpp>

#include "vdb_bake/scene/scene.h"
#include "vdb_bake/scene/texture.h"

namespace vdb_bake {

/// Imports one mesh file; positions are transformed by @p transform (world = M * local).
Scene importMesh(const std::string& path, const glm::dmat4& transform = glm::dmat4(1.0));

/// Loads a scene: a `.json` scene file, or a single mesh file used as the whole scene, and
/// decodes its textures (openSceneTextures) after @p beforeTextures has seen their headers (the
/// job's --memory-limit check). Throws InputError when the result has no triangles.
Scene loadScene(const std::string& path, const TextureBudgetCheck& beforeTextures = {});

/// Loads a JSON scene file (see docs/SCENE_FORMAT.md). Unknown keys are errors.
Scene loadSceneJson(const std::string& path);

/// Throws InputError "@p where: material 'NAME' has albedo outside [0, 1]" (or negative or
/// non-finite emission), or "@p where: material 'NAME': roughness -0.1 is not in [0, 1]" (the
/// same for metallic, specular and transmission; "ior 0.5 is not a finite number >= 1"): the
/// rule every importer applies to a material.
void validateMaterial(const std::string& where, const Material& m);

/// True when @p path has an extension importMesh understands.
bool isMeshExtension(const std::string& path);

}  // namespace vdb_bake
