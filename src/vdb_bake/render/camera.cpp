#include "vdb_bake/render/camera.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "vdb_bake/scene/camera_rules.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

PinholeCamera::PinholeCamera(const Camera& c, int width, int height)
    : mEye(c.eye), mWidth(width), mHeight(height) {
    if (width <= 0 || height <= 0)
        throw UsageError(
            VDB_OPT("width") "/" VDB_OPT("height") ": image size must be positive, got " +
            std::to_string(width) + "x" + std::to_string(height));
    // The scene's camera rules (scene/camera_rules.h): a camera of a file was checked by them
    // when it loaded, the options of a render job by its validate; a camera made in code meets
    // them here.
    const std::string problem = cameraProblem(c);
    if (!problem.empty()) throw UsageError("camera: " + problem);
    mForward = glm::normalize(glm::dvec3(c.target) - glm::dvec3(c.eye));
    mRight = glm::normalize(glm::cross(mForward, glm::dvec3(c.up)));
    mUp = glm::cross(mRight, mForward);
    const double t = std::tan(glm::radians(double(c.fovDegrees)) * 0.5);
    const double aspect = double(width) / double(height);
    if (c.fovAxis == FovAxis::Vertical) {  // glTF yfov: the height, portrait or landscape
        mTanY = t;
        mTanX = t * aspect;
    } else {
        mTanX = aspect >= 1.0 ? t * aspect : t;
        mTanY = aspect >= 1.0 ? t : t / aspect;
    }
}

glm::dvec3 PinholeCamera::ray(float px, float py) const {
    const double sx = (2.0 * double(px) / double(mWidth) - 1.0) * mTanX;
    const double sy = (1.0 - 2.0 * double(py) / double(mHeight)) * mTanY;
    return glm::normalize(mForward + sx * mRight + sy * mUp);
}

}  // namespace vdb_bake
