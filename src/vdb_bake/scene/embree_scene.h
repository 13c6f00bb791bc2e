// Ray tracing of the scene's triangles with Embree 3.
//
// Part of the scene stage; used by the photon tracer and the renderer. Owns the Embree device and
// scene through RAII handles, registers a device error callback (errors become InternalError),
// and commits the scene once. Thread-safe: any number of threads may trace at once.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"

struct RTCDeviceTy;
struct RTCSceneTy;

namespace vdb_bake {

struct Hit {
    float t = std::numeric_limits<float>::infinity();  ///< ray parameter, world units
    uint32_t triangle = ~0u;                           ///< index into Scene::triangles
    /// Embree's barycentric coordinates of the hit: x = (1-u-v) v0 + u v1 + v v2.
    float u = 0.f, v = 0.f;
    bool valid() const { return triangle != ~0u; }
};

class EmbreeScene {
public:
    /// Builds the acceleration structure over @p scene (which must outlive this object).
    explicit EmbreeScene(const Scene& scene);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    /// Closest hit along org + t*dir, t in (tnear, tfar). World space; dir need not be unit.
    Hit intersect(const glm::vec3& org, const glm::vec3& dir, float tnear = 0.f,
                  float tfar = std::numeric_limits<float>::infinity()) const;
    /// True when anything blocks org + t*dir for t in (tnear, tfar).
    bool occluded(const glm::vec3& org, const glm::vec3& dir, float tnear, float tfar) const;

    const Scene& scene() const { return mScene; }
    /// Ray-origin offset that avoids self-intersection, world units (scales with the scene).
    float epsilon() const { return mEpsilon; }
    /// Unit geometric normal of triangle @p tri (front = counter-clockwise).
    const glm::vec3& normal(uint32_t tri) const { return mNormals[tri]; }
    /// Where a ray from @p org (outside the scene) should start so that Embree's float
    /// arithmetic works at the scene's scale: the ray parameter, found in double, at which
    /// org + t*dir enters the scene's bounding box grown by a margin; 0 when @p org is inside
    /// that box, +inf when the ray misses it (it then hits nothing). A camera 1e9 scene sizes
    /// away hits the wrong triangles when traced from its own position.
    double entryParameter(const glm::dvec3& org, const glm::dvec3& dir) const;
    /// The point of the hit on its triangle, from the barycentric coordinates: on the triangle's
    /// plane to the rounding of the scene's own coordinates however far the ray came from
    /// (org + t*dir is off the plane by the rounding of |org| + t: from a camera 1e5 scene sizes
    /// away that is more than epsilon(), and shadow rays start behind the surface).
    glm::vec3 surfacePoint(const Hit& h) const {
        const glm::vec3 a = mScene.vertex(h.triangle, 0);
        return a + h.u * (mScene.vertex(h.triangle, 1) - a) +
               h.v * (mScene.vertex(h.triangle, 2) - a);
    }

private:
    const Scene& mScene;
    std::string mError;  // filled by the device error callback
    std::unique_ptr<RTCDeviceTy, void (*)(RTCDeviceTy*)> mDevice;
    std::unique_ptr<RTCSceneTy, void (*)(RTCSceneTy*)> mRtcScene;
    std::vector<glm::vec3> mNormals;
    float mEpsilon = 1e-4f;
    glm::dvec3 mEntryLo{0.0}, mEntryHi{0.0};  // the bounding box grown by the entry margin
};

}  // namespace vdb_bake
