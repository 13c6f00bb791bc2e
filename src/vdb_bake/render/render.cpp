#include "vdb_bake/render/render.h"
#include "vdb_bake/render/pixel_sampler.h"
#include "vdb_bake/cache/octree_source.h"
#include "vdb_bake/util/constants.h"

#include <atomic>
#include <chrono>
#include <optional>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include "vdb_bake/cache/query.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

RenderMode parseRenderMode(const std::string& s) {
    if (s == "direct") return RenderMode::Direct;
    if (s == "gather") return RenderMode::Gather;
    if (s == "path") return RenderMode::Path;
    throw UsageError("--mode: unknown mode '" + s + "' (use direct, gather or path)");
}

const char* renderModeName(RenderMode m) {
    switch (m) {
        case RenderMode::Direct: return "direct";
        case RenderMode::Gather: return "gather";
        case RenderMode::Path: return "path";
    }
    return "?";
}

float gatherFootprint(float distance, float cosTheta, int gatherRays) {
    const float c = std::max(cosTheta, kMinFootprintCosine);
    return distance * std::sqrt(float(kPi) / (float(gatherRays) * c));
}

void validate(const RenderOptions& o) {
    if (o.width <= 0 || o.height <= 0 || o.width > 65536 || o.height > 65536)
        throw UsageError("--width/--height: must be in [1, 65536], got " + std::to_string(o.width) +
                         "x" + std::to_string(o.height));
    if (o.spp < 1 || o.spp > 1 << 20) throw UsageError("--spp: must be in [1, 1048576]");
    if (o.shadeSpp < 0 || o.shadeSpp > o.spp)
        throw UsageError("--shade-spp: must be in [1, --spp] (got " + std::to_string(o.shadeSpp) + " with --spp " +
                         std::to_string(o.spp) + "), or 0 for automatic");
    if (o.gatherRays < 1 || o.gatherRays > 1 << 16) throw UsageError("--gather-rays: must be in [1, 65536]");
    if (o.lightSamples < 1 || o.lightSamples > 1024) throw UsageError("--light-samples: must be in [1, 1024]");
    if (o.maxDepth < 1) throw UsageError("--path-depth: must be >= 1");
}

namespace {


struct Counters {
    uint64_t primary = 0, shadow = 0, gather = 0, path = 0, queries = 0;
    double querySeconds = 0.0;
    uint64_t mipLookups = 0;
    double mipLevelSum = 0.0;
};

class Shader {
public:
    Shader(const EmbreeScene& rt, const LightSet& lights, const IrradianceSource* source,
           const RenderOptions& o, float pixelAngle, Counters& c)
        : mRt(rt), mScene(rt.scene()), mLights(lights), mOpt(o), mC(c),
          mM2(float(rt.scene().metersPerUnit * rt.scene().metersPerUnit)),
          mFootprints(source && source->usesFootprint()), mPixelAngle(pixelAngle) {
        if (source) mQuery = source->makeLookup();
        mGatherHits.reserve(size_t(o.gatherRays));
    }

    // Adds what the lookup object counted (MIP levels read) to the counters; call once, at the end.
    void finish() {
        if (mQuery) mQuery->addMipLevelStats(mC.mipLevelSum, mC.mipLookups);
    }

    // What a camera ray sees, split into the emission it meets (Le) and the light the surface
    // reflects (Lr): the film averages Le over all of a pixel's rays and Lr over its shaded ones.
    struct Radiance {
        glm::vec3 emitted{0.f}, reflected{0.f};
    };

    // The stratified points of the pixel being shaded (each pair of dimensions its own
    // scrambled sequence), numbered across the pixel's shaded samples: light sample j of
    // shaded sample s is point s * lightSamples + j, gather ray k is s * gatherRays + k.
    void beginPixel(uint64_t seed, uint64_t pixel) {
        mLightPoints = PixelSampler(seed, pixel, kLightDimension);
        mGatherPoints = PixelSampler(seed, pixel, kGatherDimension);
        mBouncePoints = PixelSampler(seed, pixel, kBounceDimension);
    }

    // @p sample: index of this shaded sample in its pixel (beginPixel first).
    // @p eye, @p ray: the camera ray, in double (PinholeCamera::ray).
    Radiance radiance(const glm::dvec3& eye, const glm::dvec3& ray, Rng& rng, uint32_t sample) {
        ++mC.primary;
        Radiance r;
        double t0 = 0.0;
        const glm::vec3 dir(ray);
        const Hit h = cameraHit(eye, ray, &t0);
        if (!h.valid()) {
            r.emitted = mLights.environmentRadiance();  // the sky (zero without one)
            return r;
        }
        const Material& m = material(h.triangle);
        const glm::vec3 ng = mRt.normal(h.triangle);
        const bool front = glm::dot(ng, dir) < 0.f;
        const glm::vec3 n = front ? ng : -ng;  // normal on the viewer's side
        // A camera ray may start far from the scene: the hit point from its triangle, not from t.
        const glm::vec3 x = mRt.surfacePoint(h);
        if (front) r.emitted = m.emission;
        const glm::vec3 albedo = surfaceAlbedo(mScene, h.triangle, h.u, h.v);  // textured or not
        switch (mOpt.mode) {
            case RenderMode::Direct: {
                r.reflected = albedo * kInvPiF * query(x, n, float(t0 + h.t) * mPixelAngle);
                break;
            }
            case RenderMode::Gather: {
                const uint32_t ls = uint32_t(mOpt.lightSamples), gs = uint32_t(mOpt.gatherRays);
                glm::vec3 E = directIrradiance(x, n, rng, mOpt.lightSamples, &mLightPoints, sample * ls);
                E += gatherIrradiance(x, n, rng, sample * gs);
                r.reflected = albedo * kInvPiF * E;
                break;
            }
            case RenderMode::Path: {
                r.reflected = pathFrom(x, n, albedo, rng, sample);
                break;
            }
        }
        return r;
    }

    // Emission seen along a camera ray, nothing else (the film's unshaded rays).
    glm::vec3 emission(const glm::dvec3& eye, const glm::dvec3& ray) {
        ++mC.primary;
        double t0 = 0.0;
        const glm::vec3 dir(ray);
        const Hit h = cameraHit(eye, ray, &t0);
        if (!h.valid()) return mLights.environmentRadiance();
        if (glm::dot(mRt.normal(h.triangle), dir) >= 0.f) return glm::vec3(0.f);
        return material(h.triangle).emission;
    }

private:
    // The first hit of a camera ray from @p eye, traced from where it enters the scene's box
    // (EmbreeScene::entryParameter) when the eye is outside it; *t0 = that start's distance.
    // That start, in double, keeps a far camera's rays where they were aimed.
    Hit cameraHit(const glm::dvec3& eye, const glm::dvec3& ray, double* t0) const {
        *t0 = mRt.entryParameter(eye, ray);
        if (*t0 == 0.0) return mRt.intersect(glm::vec3(eye), glm::vec3(ray));
        if (!std::isfinite(*t0)) return Hit{};
        return mRt.intersect(glm::vec3(eye + *t0 * ray), glm::vec3(ray));
    }

    const Material& material(uint32_t tri) const {
        return mScene.materials[mScene.triangleMaterial[tri]];
    }

    // @p footprint: world-space width of the primary ray's pixel cone at x.
    glm::vec3 query(const glm::vec3& x, const glm::vec3& n, float footprint) {
        ++mC.queries;
        const openvdb::Vec3f p(x.x, x.y, x.z), nn(n.x, n.y, n.z);
        openvdb::Vec3f e;
        if (mFootprints) mQuery->lookupFiltered(&p, &nn, &footprint, &e, 1);
        else mQuery->lookupBatch(&p, &nn, &e, 1);
        return {e.x(), e.y(), e.z()};
    }

    // Irradiance (W/m^2) at x on side n from the lights, `samples` shadow rays; with @p points,
    // shadow ray s takes point first + s of them (light choice, then position on the light),
    // else independent numbers from @p rng.
    glm::vec3 directIrradiance(const glm::vec3& x, const glm::vec3& n, Rng& rng, int samples,
                               const PixelSampler* points = nullptr, uint32_t first = 0) {
        glm::vec3 E(0.f);
        const glm::vec3 o = x + mRt.epsilon() * n;
        for (int s = 0; s < samples; ++s) {
            glm::vec2 u;
            size_t li;
            if (points) {
                u = points->sample(first + uint32_t(s));
                li = mLights.choose(u.x, u.x);
            } else {
                li = mLights.choose(rng.uniform());
                u.x = rng.uniform();
                u.y = rng.uniform();
            }
            const LightSet::Light& l = mLights.lights()[li];
            const float pl = float(mLights.probability(li));
            if (l.atInfinity()) {
                // Sun: E_perp cos; sky: cosine-distributed directions, L cos / (cos / pi) = pi L.
                // The shadow ray has no end.
                glm::vec3 w, contrib;
                if (l.type == LightSet::Type::Directional) {
                    w = -l.direction;
                    const float cosx = glm::dot(n, w);
                    if (cosx <= 0.f) continue;
                    contrib = l.irradiance * cosx;
                } else {
                    w = sampleCosineHemisphere(n, u.x, u.y);
                    contrib = float(kPi) * l.radiance;
                }
                ++mC.shadow;
                if (mRt.occluded(o, w, 0.f, std::numeric_limits<float>::infinity())) continue;
                E += contrib / pl;
                continue;
            }
            glm::vec3 y, contrib;
            if (l.type == LightSet::Type::Spot) {
                y = l.position;
                const glm::vec3 d = y - o;
                const float d2 = glm::dot(d, d);
                const float dist = std::sqrt(d2);
                const float cosx = glm::dot(n, d) / dist;
                if (cosx <= 0.f) continue;
                const float f = spotFalloff(-glm::dot(l.direction, d) / dist, l.cosInner, l.cosOuter);
                if (f <= 0.f) continue;
                contrib = l.intensity * (f * cosx / (d2 * mM2));
            } else if (l.isPoint()) {
                y = l.position;
                const glm::vec3 d = y - o;
                const float d2 = glm::dot(d, d);
                const float cosx = glm::dot(n, d) / std::sqrt(d2);
                if (cosx <= 0.f) continue;
                contrib = l.power * float(1.0 / kFourPi) * cosx / (d2 * mM2);
            } else {
                const glm::vec3 b = sampleTriangleBarycentric(u.x, u.y);
                const auto& t = mScene.triangles[l.triangle];
                y = b.x * mScene.positions[t[0]] + b.y * mScene.positions[t[1]] + b.z * mScene.positions[t[2]];
                const glm::vec3 d = y - o;
                const float d2 = glm::dot(d, d);
                const float dist = std::sqrt(d2);
                const float cosx = glm::dot(n, d) / dist;
                const float cosl = -glm::dot(mRt.normal(l.triangle), d) / dist;  // emits from the front
                if (cosx <= 0.f || cosl <= 0.f) continue;
                // Le cos cos / d^2 / pdf_area, pdf_area = 1/A (world units cancel).
                contrib = material(l.triangle).emission * (cosx * cosl * l.area / d2);
            }
            ++mC.shadow;
            const glm::vec3 d = y - o;
            const float dist = glm::length(d);
            if (mRt.occluded(o, d / dist, 0.f, dist * (1.f - 1e-4f) - mRt.epsilon())) continue;
            E += contrib / pl;
        }
        return E / float(samples);
    }

    // Indirect irradiance at x from gather rays answered by the cache: mean of albedo(y) E(y)
    // (cosine sampling cancels the cosine and pi). Traces all rays first (prefetching each hit's
    // cache record as it comes), then queries in one timed loop, so the query share of the
    // frame can be reported; the prefetches are outside that loop, so the honest query share
    // is measured by bench/compare against a frame without a cache.
    // Gather ray g takes the pixel's gather point first + g.
    glm::vec3 gatherIrradiance(const glm::vec3& x, const glm::vec3& n, Rng& rng, uint32_t first) {
        (void)rng;
        const glm::vec3 o = x + mRt.epsilon() * n;
        mGatherHits.clear();
        mW.clear();
        for (int g = 0; g < mOpt.gatherRays; ++g) {
            const glm::vec2 u = mGatherPoints.sample(first + uint32_t(g));
            const glm::vec3 d = sampleCosineHemisphere(n, u.x, u.y);
            ++mC.gather;
            const Hit h = mRt.intersect(o, d);
            if (!h.valid()) continue;
            const glm::vec3 ng = mRt.normal(h.triangle);
            const glm::vec3 y = o + h.t * d;
            mQuery->prefetch(openvdb::Vec3f(y.x, y.y, y.z));  // overlaps the next ray
            mGatherHits.push_back({y, glm::dot(ng, d) < 0.f ? ng : -ng,
                                   surfaceAlbedo(mScene, h.triangle, h.u, h.v)});
            if (mFootprints) mW.push_back(gatherFootprint(h.t, glm::dot(d, n), mOpt.gatherRays));
        }
        const size_t count = mGatherHits.size();
        mP.resize(count);
        mN.resize(count);
        mE.resize(count);
        for (size_t k = 0; k < count; ++k) {
            const GatherHit& gh = mGatherHits[k];
            mP[k] = openvdb::Vec3f(gh.p.x, gh.p.y, gh.p.z);
            mN[k] = openvdb::Vec3f(gh.n.x, gh.n.y, gh.n.z);
        }
        const auto t0 = std::chrono::steady_clock::now();
        if (mFootprints) mQuery->lookupFiltered(mP.data(), mN.data(), mW.data(), mE.data(), count);
        else mQuery->lookupBatch(mP.data(), mN.data(), mE.data(), count);
        mC.querySeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        mC.queries += count;
        glm::vec3 sum(0.f);
        for (size_t k = 0; k < count; ++k)
            sum += mGatherHits[k].albedo * glm::vec3(mE[k].x(), mE[k].y(), mE[k].z());
        return sum / float(mOpt.gatherRays);
    }

    // Reflected radiance at x (albedo a, normal n) by path tracing with NEE; emission reached by
    // bounce rays is not added (light sampling accounts for it). The first vertex's light
    // sample and bounce take the pixel's stratified points (index @p sample), deeper ones rng.
    glm::vec3 pathFrom(glm::vec3 x, glm::vec3 n, glm::vec3 a, Rng& rng, uint32_t sample) {
        glm::vec3 L(0.f), T(1.f);
        for (int depth = 0; depth < mOpt.maxDepth; ++depth) {
            L += T * a * kInvPiF * directIrradiance(x, n, rng, 1, depth == 0 ? &mLightPoints : nullptr, sample);
            const float q = std::max(a.x, std::max(a.y, a.z));
            if (q <= 0.f || rng.uniform() >= q) break;
            T *= a / q;
            const glm::vec3 o = x + mRt.epsilon() * n;
            glm::vec2 u;
            if (depth == 0) {
                u = mBouncePoints.sample(sample);
            } else {
                u.x = rng.uniform();
                u.y = rng.uniform();
            }
            const glm::vec3 d = sampleCosineHemisphere(n, u.x, u.y);
            ++mC.path;
            const Hit h = mRt.intersect(o, d);
            if (!h.valid()) break;
            const glm::vec3 ng = mRt.normal(h.triangle);
            x = o + h.t * d;
            n = glm::dot(ng, d) < 0.f ? ng : -ng;
            a = surfaceAlbedo(mScene, h.triangle, h.u, h.v);
        }
        return L;
    }

    struct GatherHit {
        glm::vec3 p, n, albedo;
    };
    const EmbreeScene& mRt;
    const Scene& mScene;
    const LightSet& mLights;
    const RenderOptions& mOpt;
    Counters& mC;
    float mM2;
    bool mFootprints;   // the source filters by ray footprint: compute and pass them
    float mPixelAngle;  // radians per pixel of the camera (primary-ray footprint per unit distance)
    std::unique_ptr<IrradianceLookup> mQuery;
    static constexpr uint32_t kLightDimension = 1, kGatherDimension = 2, kBounceDimension = 3;
    PixelSampler mLightPoints{0, 0, kLightDimension}, mGatherPoints{0, 0, kGatherDimension},
        mBouncePoints{0, 0, kBounceDimension};
    std::vector<GatherHit> mGatherHits;
    std::vector<openvdb::Vec3f> mP, mN, mE;  // gather-hit batch for the cache
    std::vector<float> mW;                   // its footprints, world units (mFootprints only)
};

}  // namespace

Image renderImage(const EmbreeScene& rt, const LightSet& lights, const OctreeCache* cache,
                  const PinholeCamera& camera, const RenderOptions& o, RenderStats* stats,
                  const ProgressFn& progress) {
    if (!cache) return renderImage(rt, lights, static_cast<const IrradianceSource*>(nullptr), camera, o, stats, progress);
    OctreeSource source(*cache);
    return renderImage(rt, lights, &source, camera, o, stats, progress);
}

Image renderImage(const EmbreeScene& rt, const LightSet& lights, const IrradianceSource* cache,
                  const PinholeCamera& camera, const RenderOptions& o, RenderStats* stats,
                  const ProgressFn& progress, const Interrupter* interrupter) {
    validate(o);
    if (!cache && o.mode != RenderMode::Path)
        throw InternalError("renderImage: a cache is required in direct and gather modes");
    const auto t0 = std::chrono::steady_clock::now();
    Image img;
    img.width = o.width;
    img.height = o.height;
    img.rgb.assign(size_t(o.width) * o.height * 3, 0.f);
    const int shaded = shadedSamples(o);
    std::vector<Counters> rowCounters(size_t(o.height));
    std::atomic<uint64_t> rowsDone{0};
    const glm::dvec3 eye(camera.eye());
    tbb::parallel_for(0, o.height, [&](int y) {
        Counters& c = rowCounters[size_t(y)];
        Shader shader(rt, lights, cache, o, camera.pixelAngle(), c);
        for (int x = 0; x < o.width; ++x) {
            checkInterrupt(interrupter);
            const uint64_t pixel = uint64_t(y) * uint64_t(o.width) + uint64_t(x);
            Rng rng(o.seed, pixel);
            const PixelSampler film(o.seed, pixel);
            shader.beginPixel(o.seed, pixel);
            // Two unbiased box-filter estimates added: emission over all spp rays, reflected
            // light over the first `shaded` (a prefix of the sequence, itself well spread).
            glm::vec3 emitted(0.f), reflected(0.f);
            for (int s = 0; s < o.spp; ++s) {
                const glm::vec2 u = film.sample(uint32_t(s));
                const glm::dvec3 d = camera.ray(float(x) + u.x, float(y) + u.y);
                if (s < shaded) {
                    const Shader::Radiance r = shader.radiance(eye, d, rng, uint32_t(s));
                    emitted += r.emitted;
                    reflected += r.reflected;
                } else {
                    emitted += shader.emission(eye, d);
                }
            }
            const glm::vec3 sum = emitted / float(o.spp) + reflected / float(shaded);
            for (int k = 0; k < 3; ++k) img.rgb[pixel * 3 + size_t(k)] = sum[k];
        }
        shader.finish();
        const uint64_t d = ++rowsDone;
        if (progress) progress(d, uint64_t(o.height));
    });
    if (stats) {
        RenderStats st;
        for (const auto& c : rowCounters) {
            st.primaryRays += c.primary;
            st.shadowRays += c.shadow;
            st.gatherRays += c.gather;
            st.pathRays += c.path;
            st.cacheQueries += c.queries;
            st.cacheQuerySeconds += c.querySeconds;
            st.mipLookups += c.mipLookups;
            st.mipLevelSum += c.mipLevelSum;
        }
        st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        *stats = st;
    }
    return img;
}

}  // namespace vdb_bake
