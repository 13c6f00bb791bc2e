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

private:
    const Scene& mScene;
    std::string mError;  // filled by the device error callback
    std::unique_ptr<RTCDeviceTy, void (*)(RTCDeviceTy*)> mDevice;
    std::unique_ptr<RTCSceneTy, void (*)(RTCSceneTy*)> mRtcScene;
    std::vector<glm::vec3> mNormals;
    float mEpsilon = 1e-4f;
};

}  // namespace vdb_bake
