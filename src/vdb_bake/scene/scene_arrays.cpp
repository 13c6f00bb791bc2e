#include "vdb_bake/scene/scene_arrays.h"
#include "vdb_bake/scene/camera_rules.h"

#include <cmath>

#include <glm/geometric.hpp>

#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

Scene sceneFromArrays(const SceneArrays& a) {
    const std::string& where = a.name;
    if (a.vertexCount && !a.vertices) throw InputError(where + ": vertices: no data");
    if (a.triangleCount && !a.triangles) throw InputError(where + ": triangles: no data");
    if (a.materials.empty())
        throw InputError(where + ": materials: at least one material is needed");
    if (a.vertexCount > size_t(UINT32_MAX))
        throw InputError(where + ": vertices: " + std::to_string(a.vertexCount) +
                         " rows, more than 2^32 - 1");
    Scene scene;
    scene.sourcePath = a.name;
    scene.metersPerUnit = a.metersPerUnit;
    for (const Material& m : a.materials) validateMaterial(where, m);
    scene.materials = a.materials;

    scene.positions.reserve(a.vertexCount);
    for (size_t i = 0; i < a.vertexCount; ++i) {
        const float* v = a.vertices + 3 * i;
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(v[k]))
                throw InputError(where + ": vertices: row " + std::to_string(i) +
                                 " has a non-finite coordinate");
            if (std::abs(double(v[k])) > kMaxWorldCoordinate)
                throw InputError(where + ": vertices: row " + std::to_string(i) +
                                 " has a coordinate beyond " + kMaxWorldCoordinateText);
        }
        scene.positions.emplace_back(v[0], v[1], v[2]);
    }
    scene.triangles.reserve(a.triangleCount);
    scene.triangleMaterial.reserve(a.triangleCount);
    for (size_t t = 0; t < a.triangleCount; ++t) {
        const uint32_t* idx = a.triangles + 3 * t;
        for (int k = 0; k < 3; ++k)
            if (idx[k] >= a.vertexCount)
                throw InputError(where + ": triangles: row " + std::to_string(t) +
                                 " references vertex " + std::to_string(idx[k]) + " of " +
                                 std::to_string(a.vertexCount));
        const uint32_t material = a.materialIndices ? a.materialIndices[t] : 0u;
        if (material >= a.materials.size())
            throw InputError(where + ": material_indices: row " + std::to_string(t) +
                             " references material " + std::to_string(material) + " of " +
                             std::to_string(a.materials.size()));
        // The importers' rule (scene/import.cpp): zero-area triangles are dropped and counted.
        const glm::dvec3 p0(scene.positions[idx[0]]), p1(scene.positions[idx[1]]),
            p2(scene.positions[idx[2]]);
        if (glm::length(glm::cross(p1 - p0, p2 - p0)) == 0.0) {
            ++scene.skippedDegenerate;
            continue;
        }
        scene.triangles.push_back({idx[0], idx[1], idx[2]});
        scene.triangleMaterial.push_back(material);
    }
    if (scene.triangles.empty())
        throw InputError(
            where + ": scene has no triangles" +
            (scene.skippedDegenerate
                 ? " (all " + std::to_string(scene.skippedDegenerate) + " triangles are degenerate)"
                 : std::string()));

    scene.pointLights = a.pointLights;
    scene.spotLights = a.spotLights;
    scene.directionalLights = a.directionalLights;
    scene.areaLights = a.areaLights;
    scene.environment = a.environment;
    for (size_t i = 0; i < a.cameras.size(); ++i) {
        const Camera& c = a.cameras[i];
        const std::string cam = where + ": camera '" + c.name + "'";
        const std::string problem = cameraProblem(c);
        if (!problem.empty()) throw InputError(cam + ": " + problem);
    }
    scene.cameras = a.cameras;
    checkSceneLimits(scene);  // also refuses zero and non-finite light directions
    for (SpotLight& l : scene.spotLights) l.direction = glm::normalize(l.direction);
    for (DirectionalLight& l : scene.directionalLights) l.direction = glm::normalize(l.direction);
    for (AreaLight& l : scene.areaLights) {
        l.direction = glm::normalize(l.direction);
        l.xAxis = glm::normalize(l.xAxis);
    }
    return scene;
}

}  // namespace vdb_bake
