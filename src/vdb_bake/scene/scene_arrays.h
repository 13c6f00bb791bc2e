// A scene built from arrays in memory (vertices, triangles, per-triangle material indices,
// materials, lights, cameras) instead of a file: what a DCC or a Python script hands over
// without writing a mesh (the Python module's Scene.from_arrays, python/).
//
// Scene stage, beside scene/import.h: the same checks as a loaded file (finite vertices within
// kMaxWorldCoordinate, indices in range, materials in range, degenerate triangles dropped and
// counted, no triangles refused, checkSceneLimits), with errors naming the array and the row
// ("triangles: row 3 references vertex 90 of 80"). Units as in scene.h: world units, W, W/sr,
// W/m^2, W/(sr m^2).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

struct SceneArrays {
    /// Name used as the scene's source path in messages and in the files' `scene_file`.
    std::string name = "<arrays>";
    const float* vertices = nullptr;  ///< vertexCount x 3, world space, row-major
    size_t vertexCount = 0;
    const uint32_t* triangles = nullptr;  ///< triangleCount x 3 vertex indices, CCW = front
    size_t triangleCount = 0;
    /// triangleCount material indices into materials; null: every triangle uses material 0.
    const uint32_t* materialIndices = nullptr;
    std::vector<Material> materials;  ///< at least one
    std::vector<PointLight> pointLights;
    std::vector<SpotLight> spotLights;
    std::vector<DirectionalLight> directionalLights;
    std::vector<AreaLight> areaLights;
    EnvironmentLight environment;
    std::vector<Camera> cameras;
    double metersPerUnit = 1.0;  ///< size of one world unit in metres
};

/// The scene @p arrays describe (copied: the arrays may be freed afterwards). Throws InputError
/// naming the array, row or material for bad input, and like loadScene for a scene without
/// triangles (all degenerate) or beyond the limits of scene.h.
Scene sceneFromArrays(const SceneArrays& arrays);

}  // namespace vdb_bake
