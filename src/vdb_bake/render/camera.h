// Pinhole camera (glm::lookAt convention): forward = normalize(target - eye),
// right = forward x up, so with +y up and the camera looking down +z, +x is on the left (the
// bundled Cornell box shows its red wall, at large x, on the left). The field of view spans the
// shorter image axis, or the image height for a camera whose fovAxis is Vertical (glTF yfov).
//
// Pipeline position: cache -> **image**.
#pragma once

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Throws UsageError naming camera @p name unless @p v (eye, target or up, world space) is
/// finite and within kMaxWorldCoordinate (the scene's coordinate limit, scene/scene.h), beyond
/// which Embree's intersection arithmetic overflows.
void checkCameraVector(const glm::vec3& v, const std::string& name);

class PinholeCamera {
public:
    /// Throws UsageError when eye == target, up is parallel to the view direction, the fov is
    /// outside (0, 180) or the image size is not positive.
    PinholeCamera(const Camera& c, int width, int height);

    /// Unit world-space direction through film position (px, py) in pixels; (0,0) is the top-left
    /// corner of the image, x to the right, y down. Found in double: a narrow field of view far
    /// from the scene turns pixels into angles below a float direction's resolution (~6e-8).
    glm::dvec3 ray(float px, float py) const;
    /// ray() rounded to float.
    glm::vec3 direction(float px, float py) const { return glm::vec3(ray(px, py)); }
    const glm::vec3& eye() const { return mEye; }
    /// Angle one pixel subtends at the image centre, radians (square pixels): the width of a
    /// primary ray's footprint per unit distance, for MIP lookups.
    float pixelAngle() const { return float(2.0 * mTanY / double(mHeight)); }

private:
    glm::vec3 mEye;
    glm::dvec3 mForward, mRight, mUp;
    double mTanX, mTanY;
    int mWidth, mHeight;
};

}  // namespace vdb_bake
