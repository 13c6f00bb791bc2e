// The rules a camera must meet to be rendered, wherever it comes from: a JSON scene's `cameras`,
// Scene.from_arrays (scene_arrays.h), and the renderer's PinholeCamera, which also takes the
// CLI's --eye/--target/--up/--fov (render/camera.h, pipeline/render_job.h). One rule and one text
// per check; the caller says where the camera came from and which error it is (a file's
// InputError, an option's UsageError), so a camera is refused where it is read, by a message
// naming the file or option and the camera.
#pragma once

#include <cmath>
#include <string>

#include <glm/geometric.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Empty when @p degrees is a field of view a camera can have, else the rule ("must be in (0,
/// 180) degrees"), for the caller to put after the option's or key's name.
inline std::string fovProblem(double degrees) {
    return degrees > 0.0 && degrees < 180.0 ? "" : "must be in (0, 180) degrees";
}

/// Empty when every coordinate of world-space @p v is finite and within kMaxWorldCoordinate,
/// else the rule, for the caller to put after the vector's name.
inline std::string coordinatesProblem(const glm::vec3& v) {
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(v[k]) || std::abs(v[k]) > kMaxWorldCoordinate)
            return std::string("coordinates must be finite and within ") + kMaxWorldCoordinateText +
                   " world units";
    return "";
}

/// Empty when @p c can be rendered, else why not (no file or camera name in it). Coordinates
/// are world space.
inline std::string cameraProblem(const Camera& c) {
    for (const glm::vec3* v : {&c.eye, &c.target, &c.up})
        if (!coordinatesProblem(*v).empty())
            return std::string("eye, target and up must be finite coordinates within ") +
                   kMaxWorldCoordinateText + " world units";
    const glm::vec3 f = c.target - c.eye;
    if (glm::length(f) == 0.f) return "eye and target are the same point";
    // The renderer's frame is cross(forward, up): below this it is not a direction in float.
    const float up = glm::length(c.up);
    if (up == 0.f || glm::length(glm::cross(glm::normalize(f), c.up)) < 1e-6f * up)
        return "up is zero or parallel to the view direction";
    if (!fovProblem(c.fovDegrees).empty()) return "fov " + fovProblem(c.fovDegrees);
    return "";
}

}  // namespace vdb_bake
