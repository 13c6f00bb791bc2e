#include "vdb_bake/render/camera.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "vdb_bake/scene/camera_rules.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void checkCameraVector(const glm::vec3& v, const std::string& name) {
    for (int k = 0; k < 3; ++k)
        if (!std::isfinite(v[k]) || std::abs(v[k]) > kMaxWorldCoordinate)
            throw UsageError("camera '" + name + "': eye, target and up must be finite "
                             "coordinates within " + kMaxWorldCoordinateText + " world units");
}

PinholeCamera::PinholeCamera(const Camera& c, int width, int height)
    : mEye(c.eye), mWidth(width), mHeight(height) {
    if (width <= 0 || height <= 0)
        throw UsageError("--width/--height: image size must be positive, got " +
                         std::to_string(width) + "x" + std::to_string(height));
    if (!(c.fovDegrees > 0.f && c.fovDegrees < 180.f))
        throw UsageError("--fov: must be in (0, 180) degrees");
    for (const glm::vec3* v : {&c.eye, &c.target, &c.up}) checkCameraVector(*v, c.name);
    // The scene's camera rules (scene/camera_rules.h): a camera of a file was checked by them
    // when it loaded; one of --eye/--target/--up meets them here.
    const std::string problem = cameraProblem(c);
    if (!problem.empty()) throw UsageError("camera: " + problem);
    mForward = glm::normalize(c.target - c.eye);
    mRight = glm::normalize(glm::cross(mForward, c.up));
    mUp = glm::cross(mRight, mForward);
    const float t = std::tan(glm::radians(c.fovDegrees) * 0.5f);
    const float aspect = float(width) / float(height);
    if (c.fovAxis == FovAxis::Vertical) {  // glTF yfov: the height, portrait or landscape
        mTanY = t;
        mTanX = t * aspect;
    } else {
        mTanX = aspect >= 1.f ? t * aspect : t;
        mTanY = aspect >= 1.f ? t : t / aspect;
    }
}

glm::vec3 PinholeCamera::direction(float px, float py) const {
    const float sx = (2.f * px / float(mWidth) - 1.f) * mTanX;
    const float sy = (1.f - 2.f * py / float(mHeight)) * mTanY;
    return glm::normalize(mForward + sx * mRight + sy * mUp);
}

}  // namespace vdb_bake
