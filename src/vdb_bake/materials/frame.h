// The local shading frame the BSDF (materials/bsdf.h) works in: z is the surface normal, x and
// y any two tangents completing a right-handed orthonormal basis (the model is isotropic).
//
// Materials layer (util -> scene -> materials -> cache -> ...). The basis is Duff et al. 2017,
// "Building an orthonormal basis, revisited" (JCGT 6(1)): continuous except at n.z = -1's sign
// flip, no normalisation, no branch on a threshold.
#pragma once

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace vdb_bake {

struct ShadingFrame {
    glm::vec3 s{1.f, 0.f, 0.f}, t{0.f, 1.f, 0.f}, n{0.f, 0.f, 1.f};

    /// The frame of a unit world-space normal @p normal.
    static ShadingFrame fromNormal(const glm::vec3& normal) {
        const float sign = std::copysign(1.f, normal.z);
        const float a = -1.f / (sign + normal.z);
        const float b = normal.x * normal.y * a;
        ShadingFrame f;
        f.s = glm::vec3(1.f + sign * normal.x * normal.x * a, sign * b, -sign * normal.x);
        f.t = glm::vec3(b, sign + normal.y * normal.y * a, -normal.y);
        f.n = normal;
        return f;
    }
    /// A world-space vector in the frame's coordinates.
    glm::vec3 toLocal(const glm::vec3& v) const {
        return glm::vec3(glm::dot(v, s), glm::dot(v, t), glm::dot(v, n));
    }
    /// A local vector in world space.
    glm::vec3 toWorld(const glm::vec3& v) const { return v.x * s + v.y * t + v.z * n; }
};

}  // namespace vdb_bake
