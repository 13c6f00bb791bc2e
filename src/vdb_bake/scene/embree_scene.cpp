#include "vdb_bake/scene/embree_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>

#include <glm/geometric.hpp>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {
// Embree calls this from C code, so it must not throw: it records the message, and the
// constructor checks for it after each stage.
void onEmbreeError(void* user, RTCError code, const char* str) {
    auto* msg = static_cast<std::string*>(user);
    if (msg->empty())
        *msg = "Embree error " + std::to_string(int(code)) + ": " + (str ? str : "(no message)");
}
void releaseDevice(RTCDeviceTy* d) {
    rtcReleaseDevice(d);
}
void releaseScene(RTCSceneTy* s) {
    rtcReleaseScene(s);
}
}  // namespace

EmbreeScene::EmbreeScene(const Scene& scene)
    : mScene(scene), mDevice(nullptr, releaseDevice), mRtcScene(nullptr, releaseScene) {
    mDevice.reset(rtcNewDevice(nullptr));
    if (!mDevice) throw InternalError("cannot create Embree device");
    rtcSetDeviceErrorFunction(mDevice.get(), onEmbreeError, &mError);
    mRtcScene.reset(rtcNewScene(mDevice.get()));
    rtcSetSceneBuildQuality(mRtcScene.get(), RTC_BUILD_QUALITY_HIGH);
    rtcSetSceneFlags(mRtcScene.get(), RTC_SCENE_FLAG_ROBUST);

    RTCGeometry geom = rtcNewGeometry(mDevice.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                          scene.positions.size()));
    for (size_t i = 0; i < scene.positions.size(); ++i)
        for (int k = 0; k < 3; ++k) v[3 * i + k] = scene.positions[i][k];
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                3 * sizeof(unsigned), scene.triangles.size()));
    for (size_t t = 0; t < scene.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) idx[3 * t + k] = scene.triangles[t][k];
    rtcCommitGeometry(geom);
    rtcAttachGeometry(mRtcScene.get(), geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(mRtcScene.get());
    if (!mError.empty()) throw InternalError(mError);

    mNormals.resize(scene.triangles.size());
    for (size_t t = 0; t < scene.triangles.size(); ++t)
        mNormals[t] = glm::vec3(glm::normalize(scene.geometricNormal(t)));
    const Bounds b = scene.bounds();
    const glm::dvec3 e = b.extent();
    const double m = std::max({std::abs(b.lo.x), std::abs(b.lo.y), std::abs(b.lo.z),
                               std::abs(b.hi.x), std::abs(b.hi.y), std::abs(b.hi.z)});
    // Large enough to clear float rounding of hit points at the scene's coordinate magnitude,
    // small next to any feature.
    mEpsilon = float(std::max(1e-5 * glm::length(e), 1e-6 * m));
    // Far above the float rounding of a point at the scene's coordinates (~6e-8 m), so a ray
    // started on this box is outside every triangle.
    const double margin = 64.0 * double(mEpsilon);
    mEntryLo = b.lo - glm::dvec3(margin);
    mEntryHi = b.hi + glm::dvec3(margin);
}

double EmbreeScene::entryParameter(const glm::dvec3& org, const glm::dvec3& dir) const {
    double tIn = 0.0, tOut = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        const double o = org[k], d = dir[k];
        if (d == 0.0) {
            if (o < mEntryLo[k] || o > mEntryHi[k]) return std::numeric_limits<double>::infinity();
            continue;
        }
        double a = (mEntryLo[k] - o) / d, c = (mEntryHi[k] - o) / d;
        if (a > c) std::swap(a, c);
        tIn = std::max(tIn, a);
        tOut = std::min(tOut, c);
    }
    return tIn <= tOut ? tIn : std::numeric_limits<double>::infinity();
}

EmbreeScene::~EmbreeScene() = default;

Hit EmbreeScene::intersect(const glm::vec3& org, const glm::vec3& dir, float tnear,
                           float tfar) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = org.x;
    rh.ray.org_y = org.y;
    rh.ray.org_z = org.z;
    rh.ray.dir_x = dir.x;
    rh.ray.dir_y = dir.y;
    rh.ray.dir_z = dir.z;
    rh.ray.tnear = tnear;
    rh.ray.tfar = tfar;
    rh.ray.mask = ~0u;
    rh.ray.flags = 0;
    rh.ray.time = 0.f;
    rh.ray.id = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(mRtcScene.get(), &ctx, &rh);
    Hit h;
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
        h.t = rh.ray.tfar;
        h.triangle = rh.hit.primID;
        h.u = rh.hit.u;
        h.v = rh.hit.v;
    }
    return h;
}

bool EmbreeScene::occluded(const glm::vec3& org, const glm::vec3& dir, float tnear,
                           float tfar) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r;
    r.org_x = org.x;
    r.org_y = org.y;
    r.org_z = org.z;
    r.dir_x = dir.x;
    r.dir_y = dir.y;
    r.dir_z = dir.z;
    r.tnear = tnear;
    r.tfar = tfar;
    r.mask = ~0u;
    r.flags = 0;
    r.time = 0.f;
    r.id = 0;
    rtcOccluded1(mRtcScene.get(), &ctx, &r);
    return r.tfar < 0.f;  // Embree sets tfar to -inf on a hit
}

}  // namespace vdb_bake
