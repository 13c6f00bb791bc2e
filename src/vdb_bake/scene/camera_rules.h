// The rules a camera must meet to be rendered, wherever it comes from: a JSON scene's `cameras`,
// Scene.from_arrays (scene_arrays.h), and the renderer's PinholeCamera, which also takes the
// CLI's --eye/--target/--up/--fov (render/camera.h). One text per rule; the caller says where the
// camera came from and which error it is (a file's InputError, a flag's UsageError). Before, a
// JSON camera with a zero or view-parallel up loaded and was refused only at render, by a message
// that named neither the file nor the camera.
#pragma once

#include <cmath>
#include <string>

#include <glm/geometric.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Empty when @p c can be rendered, else why not (no file or camera name in it). Coordinates
/// are world space.
inline std::string cameraProblem(const Camera& c) {
    for (const glm::vec3* v : {&c.eye, &c.target, &c.up})
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite((*v)[k]) || std::abs((*v)[k]) > kMaxWorldCoordinate)
                return std::string("eye, target and up must be finite coordinates within ") +
                       kMaxWorldCoordinateText + " world units";
    const glm::vec3 f = c.target - c.eye;
    if (glm::length(f) == 0.f) return "eye and target are the same point";
    // The renderer's frame is cross(forward, up): below this it is not a direction in float.
    const float up = glm::length(c.up);
    if (up == 0.f || glm::length(glm::cross(glm::normalize(f), c.up)) < 1e-6f * up)
        return "up is zero or parallel to the view direction";
    if (!(c.fovDegrees > 0.f && c.fovDegrees < 180.f)) return "fov must be in (0, 180) degrees";
    return "";
}

}  // namespace vdb_bake
