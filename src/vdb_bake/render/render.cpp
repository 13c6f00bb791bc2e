#include "vdb_bake/render/render.h"
#include "vdb_bake/render/pixel_sampler.h"
#include "vdb_bake/cache/octree_source.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include "vdb_bake/cache/query.h"
#include "vdb_bake/materials/bsdf.h"
#include "vdb_bake/materials/frame.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

RenderMode parseRenderMode(const std::string& s) {
    return parseEnum(kRenderModeNames, s, "mode", "mode");
}

const char* renderModeName(RenderMode m) {
    return enumName(kRenderModeNames, m);
}

float gatherFootprint(float distance, float cosTheta, int gatherRays) {
    const float c = std::max(cosTheta, kMinFootprintCosine);
    return distance * std::sqrt(float(kPi) / (float(gatherRays) * c));
}

void validate(const RenderOptions& o) {
    if (o.width <= 0 || o.height <= 0 || o.width > 65536 || o.height > 65536)
        throw UsageError(VDB_OPT("width") "/" VDB_OPT("height") ": must be in [1, 65536], got " +
                         std::to_string(o.width) + "x" + std::to_string(o.height));
    if (o.spp < 1 || o.spp > 1 << 20) throw UsageError(VDB_OPT("spp") ": must be in [1, 1048576]");
    if (o.shadeSpp < 0 || o.shadeSpp > o.spp)
        throw UsageError(VDB_OPT("shade_spp") ": must be in [1, " VDB_OPT("spp") "] (got " +
                         std::to_string(o.shadeSpp) + " with " VDB_OPT("spp") " " +
                         std::to_string(o.spp) + "), or 0 for automatic");
    if (o.gatherRaysOrDefault() < 1 || o.gatherRaysOrDefault() > kMaxGatherRays)
        throw UsageError(VDB_OPT("gather_rays") ": must be in [1, " +
                         std::to_string(kMaxGatherRays) + "]");
    if (o.lightSamplesOrDefault() < 1 || o.lightSamplesOrDefault() > kMaxLightSamples)
        throw UsageError(VDB_OPT("light_samples") ": must be in [1, " +
                         std::to_string(kMaxLightSamples) + "]");
    if (o.maxDepthOrDefault() < 1) throw UsageError(VDB_OPT("path_depth") ": must be >= 1");
}

namespace {

struct Counters {
    uint64_t primary = 0, shadow = 0, gather = 0, path = 0, queries = 0;
    double querySeconds = 0.0;
    uint64_t mipLookups = 0;
    double mipLevelSum = 0.0;
};

constexpr float kInfinity = std::numeric_limits<float>::infinity();

// Which light a shadow ray goes to. By default as the photons: by power (LightSet). A sun's or
// a sky's power is what crosses the scene's bounding sphere, so in an interior lit through a
// window they would draw most shadow rays, nearly all occluded. With lights of more than one
// group (the emissive triangles together, every other light alone), render() reweights the
// groups once, before the frame (reweight): half by power, half by the light each group brings
// to a grid of the camera's primary hits, shadows included. Either way every light keeps at
// least half its power share, so nothing it lights is missed, and the estimate is unbiased
// (sampling and the MIS weights use the same probabilities).
class LightChoice {
public:
    explicit LightChoice(const LightSet& lights) : mLights(lights) {}
    size_t choose(float u) const {
        if (mCdf.empty()) return mLights.choose(u);
        auto it = std::upper_bound(mCdf.begin(), mCdf.end(), double(u));
        return std::min(size_t(it - mCdf.begin()), mCdf.size() - 1);
    }
    size_t choose(float u, float& remapped) const {
        if (mCdf.empty()) return mLights.choose(u, remapped);
        const size_t i = choose(u);
        const double lo = i ? mCdf[i - 1] : 0.0, width = mCdf[i] - lo;
        const double r = width > 0.0 ? (double(u) - lo) / width : 0.0;
        remapped = float(std::clamp(r, 0.0, double(0x1.fffffep-1f)));
        return i;
    }
    double probability(size_t i) const {
        return mCdf.empty() ? mLights.probability(i) : mProbability[i];
    }
    double environmentProbability() const {
        if (mCdf.empty()) return mLights.environmentProbability();
        const auto& l = mLights.lights();
        return !l.empty() && l.back().type == LightSet::Type::Environment ? mProbability.back()
                                                                          : 0.0;
    }
    // The group of light i: 0 for the emissive triangles, 1 + i for any other.
    size_t group(size_t i) const { return i < mLights.roundBegin() ? 0 : 1 + i; }
    // New group weights (summing to 1) from each group's measured contribution @p light (any
    // non-negative scale; all 0: kept by power).
    void reweight(const std::vector<double>& light) {
        const size_t n = mLights.lights().size();
        std::vector<double> power(light.size(), 0.0);
        for (size_t i = 0; i < n; ++i) power[group(i)] += mLights.probability(i);
        double sum = 0.0;
        for (double c : light) sum += c;
        if (!(sum > 0.0)) return;
        mProbability.assign(n, 0.0);
        mCdf.assign(n, 0.0);
        double acc = 0.0;
        for (size_t i = 0; i < n; ++i) {
            const size_t g = group(i);
            const double weight = 0.5 * power[g] + 0.5 * light[g] / sum;
            mProbability[i] = weight * mLights.probability(i) / power[g];
            acc += mProbability[i];
            mCdf[i] = acc;
        }
        for (size_t i = 0; i < n; ++i) {
            mProbability[i] /= acc;
            mCdf[i] /= acc;
        }
        mCdf.back() = 1.0;
    }

private:
    const LightSet& mLights;
    std::vector<double> mCdf, mProbability;  // empty: the LightSet's own
};

class Shader {
public:
    Shader(const EmbreeScene& rt, const LightSet& lights, const LightChoice& choice,
           const IrradianceSource* source, const RenderOptions& o, float pixelAngle, Counters& c)
        : mRt(rt),
          mScene(rt.scene()),
          mLights(lights),
          mChoice(choice),
          mOpt(o),
          mC(c),
          mM2(float(rt.scene().metersPerUnit * rt.scene().metersPerUnit)),
          mFootprints(source && source->usesFootprint()),
          mPixelAngle(pixelAngle) {
        if (source) mQuery = source->makeLookup();
        mGatherHits.reserve(size_t(o.gatherRaysOrDefault()));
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
        if (front) r.emitted = surfaceEmission(mScene, h.triangle, h.u, h.v);
        const glm::vec3 albedo = surfaceAlbedo(mScene, h.triangle, h.u, h.v);  // textured or not
        if (mOpt.mode == RenderMode::Path) {
            r.reflected = pathFrom(h.triangle, h.u, h.v, x, ng, dir, albedo, rng, sample);
            return r;
        }
        if (!m.isLambert()) {
            r.reflected = reflectedNonLambert(vertex(h.triangle, h.u, h.v, x, ng, dir), rng, sample,
                                              float(t0 + h.t));
            return r;
        }
        switch (mOpt.mode) {
            case RenderMode::Direct: {
                r.reflected = albedo * kInvPiF * query(x, n, float(t0 + h.t) * mPixelAngle);
                break;
            }
            case RenderMode::Gather: {
                const uint32_t ls = uint32_t(mOpt.lightSamplesOrDefault()),
                               gs = uint32_t(mOpt.gatherRaysOrDefault());
                glm::vec3 E = directIrradiance(x, n, rng, mOpt.lightSamplesOrDefault(),
                                               &mLightPoints, sample * ls);
                E += gatherIrradiance(x, n, rng, sample * gs);
                r.reflected = albedo * kInvPiF * E;
                break;
            }
            case RenderMode::Path:
                break;  // above
        }
        return r;
    }

    // Adds, for each light group (LightChoice::group), the luminance of the irradiance it
    // brings to the first hit of the camera ray (four fixed points on each light, shadow rays
    // traced; an emissive triangle drawn by power within its group, whose share of the power
    // is @p triangleShare) into @p light.
    void measureLights(const glm::dvec3& eye, const glm::dvec3& ray, double triangleShare,
                       std::vector<double>& light) {
        double t0 = 0.0;
        const Hit h = cameraHit(eye, ray, &t0);
        if (!h.valid()) return;
        const glm::vec3 ng = mRt.normal(h.triangle);
        const glm::vec3 n = glm::dot(ng, glm::vec3(ray)) < 0.f ? ng : -ng;
        const glm::vec3 o = mRt.surfacePoint(h) + mRt.epsilon() * n;
        const size_t triangles = mLights.roundBegin();
        const auto luminance = [](const glm::vec3& c) {
            return 0.2126 * double(c.x) + 0.7152 * double(c.y) + 0.0722 * double(c.z);
        };
        for (const glm::vec2 u : {glm::vec2(0.25f, 0.25f), glm::vec2(0.75f, 0.25f),
                                  glm::vec2(0.25f, 0.75f), glm::vec2(0.75f, 0.75f)}) {
            LightSample ls;
            if (triangles > 0) {
                float v = 0.f;
                const size_t i = mLights.choose(float(double(u.x) * triangleShare), v);
                if (i < triangles && sampleLight(o, n, i, glm::vec2(v, u.y), ls))
                    light[0] += luminance(ls.contrib) * triangleShare / mLights.probability(i);
            }
            for (size_t i = triangles; i < mLights.lights().size(); ++i)
                if (sampleLight(o, n, i, u, ls)) light[1 + i] += luminance(ls.contrib);
        }
    }

    // Emission seen along a camera ray, nothing else (the film's unshaded rays).
    glm::vec3 emission(const glm::dvec3& eye, const glm::dvec3& ray) {
        ++mC.primary;
        double t0 = 0.0;
        const glm::vec3 dir(ray);
        const Hit h = cameraHit(eye, ray, &t0);
        if (!h.valid()) return mLights.environmentRadiance();
        if (glm::dot(mRt.normal(h.triangle), dir) >= 0.f) return glm::vec3(0.f);
        return surfaceEmission(mScene, h.triangle, h.u, h.v);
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
        if (mFootprints)
            mQuery->lookupFiltered(&p, &nn, &footprint, &e, 1);
        else
            mQuery->lookupBatch(&p, &nn, &e, 1);
        return {e.x(), e.y(), e.z()};
    }

    // One light sample (sampleLight) for a receiver at o facing n.
    struct LightSample {
        glm::vec3 w{0.f};        // unit direction towards the light
        glm::vec3 contrib{0.f};  // irradiance estimate L cos / pdf (before the light's choice)
        float cosx = 0.f;        // cos between n and w
        float pdf = 0.f;         // solid-angle density of w, choice included; 0: a delta light
    };

    // Draws a point (or direction) on light @p li from @p u for a receiver at the offset point
    // @p o facing @p n and traces its shadow ray; false when it brings nothing (behind the
    // receiver or the light, outside a spot's cone, occluded).
    bool sampleLight(const glm::vec3& o, const glm::vec3& n, size_t li, const glm::vec2& u,
                     LightSample& out) {
        const LightSet::Light& l = mLights.lights()[li];
        const float pl = float(mChoice.probability(li));
        if (l.atInfinity()) {
            // Sun: E_perp cos; sky: cosine-distributed directions, L cos / (cos / pi) = pi L.
            // The shadow ray has no end.
            glm::vec3 w, contrib;
            float cosx;
            if (l.isSunDisc()) {
                // A direction uniform over the sun's disc: L cos / (1 / solid angle).
                w = sampleUniformCone(-l.direction, l.sunOneMinusCos, u.x, u.y);
                cosx = glm::dot(n, w);
                if (cosx <= 0.f) return false;
                contrib = l.radiance * (cosx * l.sunSolidAngle);
                out.pdf = pl / l.sunSolidAngle;
            } else if (l.type == LightSet::Type::Directional) {
                w = -l.direction;
                cosx = glm::dot(n, w);
                if (cosx <= 0.f) return false;
                contrib = l.irradiance * cosx;
                out.pdf = 0.f;
            } else {
                w = sampleCosineHemisphere(n, u.x, u.y);
                cosx = glm::dot(n, w);
                contrib = float(kPi) * l.radiance;
                out.pdf = pl * std::max(cosx, 0.f) * kInvPiF;
            }
            ++mC.shadow;
            if (mRt.occluded(o, w, 0.f, std::numeric_limits<float>::infinity())) return false;
            out.w = w;
            out.contrib = contrib;
            out.cosx = cosx;
            return true;
        }
        glm::vec3 y, contrib;
        float cosx;
        out.pdf = 0.f;
        if (l.isRound()) {
            // A point of the disc facing o or of the sphere: L f cos / pdf (solid angle).
            float pdf;
            if (!LightSet::roundSample(l, o, u.x, u.y, y, pdf)) return false;
            const glm::vec3 d = y - o;
            const float dist = std::sqrt(glm::dot(d, d));
            cosx = glm::dot(n, d) / dist;
            if (cosx <= 0.f || !(pdf > 0.f)) return false;
            const float f = LightSet::roundFalloff(l, -d / dist);
            if (f <= 0.f) return false;
            contrib = l.radiance * (f * cosx / pdf);
            out.pdf = pl * pdf;
        } else if (l.type == LightSet::Type::Spot) {
            y = l.position;
            const glm::vec3 d = y - o;
            const float d2 = glm::dot(d, d);
            const float dist = std::sqrt(d2);
            cosx = glm::dot(n, d) / dist;
            if (cosx <= 0.f) return false;
            const float f = l.spot.falloff(-glm::dot(l.direction, d) / dist);
            if (f <= 0.f) return false;
            contrib = l.intensity * (f * cosx / (d2 * mM2));
        } else if (l.isPoint()) {
            y = l.position;
            const glm::vec3 d = y - o;
            const float d2 = glm::dot(d, d);
            cosx = glm::dot(n, d) / std::sqrt(d2);
            if (cosx <= 0.f) return false;
            contrib = l.power * float(1.0 / kFourPi) * cosx / (d2 * mM2);
        } else if (l.type == LightSet::Type::Shape) {
            y = LightSet::shapePoint(l, u.x, u.y);
            const glm::vec3 d = y - o;
            const float d2 = glm::dot(d, d);
            const float dist = std::sqrt(d2);
            cosx = glm::dot(n, d) / dist;
            const float cosl = -glm::dot(l.direction, d) / dist;  // it lights its front only
            if (cosx <= 0.f || cosl <= 0.f) return false;
            contrib = l.radiance * (cosx * cosl * l.area / d2);
            out.pdf = pl * d2 / (cosl * l.area);
        } else {
            const glm::vec3 b = sampleTriangleBarycentric(u.x, u.y);
            const auto& t = mScene.triangles[l.triangle];
            y = b.x * mScene.positions[t[0]] + b.y * mScene.positions[t[1]] +
                b.z * mScene.positions[t[2]];
            const glm::vec3 d = y - o;
            const float d2 = glm::dot(d, d);
            const float dist = std::sqrt(d2);
            cosx = glm::dot(n, d) / dist;
            const float cosl = -glm::dot(mRt.normal(l.triangle), d) / dist;  // emits from the front
            if (cosx <= 0.f || cosl <= 0.f) return false;
            // Le cos cos / d^2 / pdf_area, pdf_area = 1/A (world units cancel).
            contrib = surfaceEmission(mScene, l.triangle, b.y, b.z) * (cosx * cosl * l.area / d2);
            out.pdf = pl * d2 / (cosl * l.area);
        }
        ++mC.shadow;
        const glm::vec3 d = y - o;
        const float dist = glm::length(d);
        if (mRt.occluded(o, d / dist, 0.f, dist * (1.f - 1e-4f) - mRt.epsilon())) return false;
        out.w = d / dist;
        out.contrib = contrib;
        out.cosx = cosx;
        return true;
    }

    // The light chosen for shadow ray s, and its point: with @p points, point first + s of them
    // (light choice, then position on the light), else independent numbers from @p rng.
    size_t chooseLight(Rng& rng, const PixelSampler* points, uint32_t index, glm::vec2& u) const {
        if (points) {
            u = points->sample(index);
            return mChoice.choose(u.x, u.x);
        }
        const size_t li = mChoice.choose(rng.uniform());
        u.x = rng.uniform();
        u.y = rng.uniform();
        return li;
    }

    // Irradiance (W/m^2) at x on side n from the lights, `samples` shadow rays (chooseLight).
    glm::vec3 directIrradiance(const glm::vec3& x, const glm::vec3& n, Rng& rng, int samples,
                               const PixelSampler* points = nullptr, uint32_t first = 0) {
        glm::vec3 E(0.f);
        const glm::vec3 o = x + mRt.epsilon() * n;
        for (int s = 0; s < samples; ++s) {
            glm::vec2 u;
            const size_t li = chooseLight(rng, points, first + uint32_t(s), u);
            const float pl = float(mChoice.probability(li));
            LightSample ls;
            if (!sampleLight(o, n, li, u, ls)) continue;
            E += ls.contrib / pl;
        }
        return E / float(samples);
    }

    // A shading point of a material that is not Lambert: its BSDF in the frame of the geometric
    // normal (whose side is the glass's outside), wo towards the viewer.
    struct Vertex {
        glm::vec3 x, ng, n;  // point; geometric normal; normal on the viewer's side
        ShadingFrame frame;
        glm::vec3 wo;
        Bsdf bsdf;
    };
    Vertex vertex(uint32_t tri, float u, float v, const glm::vec3& x, const glm::vec3& ng,
                  const glm::vec3& dir) const {
        const ShadingFrame frame = ShadingFrame::fromNormal(ng);
        const glm::vec2 mr = surfaceMetallicRoughness(mScene, tri, u, v);
        return Vertex{x,
                      ng,
                      glm::dot(ng, dir) < 0.f ? ng : -ng,
                      frame,
                      frame.toLocal(-dir),
                      Bsdf(material(tri), surfaceAlbedo(mScene, tri, u, v), mr.x, mr.y)};
    }

    // Multiple importance sampling, power heuristic: the weight of a sample drawn with density
    // @p pdf when the other strategy would have drawn it with @p other. A delta strategy
    // (pdf 0: a point light, the glass) takes the whole weight, as the other never draws it.
    // Written as 1 / (1 + (other/pdf)^2), which stays finite when a density is huge (an area
    // light seen edge-on: pdf^2 would overflow to inf / inf).
    static float misWeight(float pdf, float other) {
        if (!(pdf > 0.f) || !(other > 0.f)) return 1.f;
        const float r = other / pdf;
        if (std::isnan(r)) return 0.5f;  // both infinite
        return 1.f / (1.f + r * r);
    }

    // Density with which light sampling would have drawn the direction from @p o to the point
    // y of area light @p tri (0 when it is none), per solid angle.
    float areaLightPdf(uint32_t tri, const glm::vec3& o, const glm::vec3& y) const {
        const size_t li = mLights.areaLightIndex(tri);
        if (li == LightSet::kNoLight) return 0.f;
        const glm::vec3 d = y - o;
        const float d2 = glm::dot(d, d);
        const float cosl = -glm::dot(mRt.normal(tri), d) / std::sqrt(d2);
        if (!(cosl > 0.f)) return 0.f;
        return float(mChoice.probability(li)) * d2 / (cosl * mLights.lights()[li].area);
    }

    // The emission of the shape lights (Blender's area lights) and of the point and spot lights
    // with a radius (none is geometry, so they block no ray) that the ray o + t d crosses from
    // their lit side before @p tmax, each weighted against light sampling's density for it when
    // @p mis (BSDF density @p pdf; 0 = a delta lobe, whole weight), else whole.
    glm::vec3 shapeLightsAlong(const glm::vec3& o, const glm::vec3& d, float tmax, float pdf,
                               bool mis) const {
        glm::vec3 L(0.f);
        // Point and spot lights with a radius, likewise.
        if (mLights.hasRoundLights())
            for (size_t i = mLights.roundBegin(); i < mLights.shapeBegin(); ++i) {
                const LightSet::Light& l = mLights.lights()[i];
                if (!l.isRound()) continue;
                float lightPdf;
                if (!(LightSet::roundHit(l, o, d, tmax, lightPdf) > 0.f)) continue;
                const float f = LightSet::roundFalloff(l, -d);
                if (f <= 0.f) continue;
                L += l.radiance *
                     (f * (mis ? misWeight(pdf, float(mChoice.probability(i)) * lightPdf) : 1.f));
            }
        for (size_t i = mLights.shapeBegin(); i < mLights.shapeEnd(); ++i) {
            const LightSet::Light& l = mLights.lights()[i];
            const float t = LightSet::shapeHit(l, o, d, tmax);
            if (!(t > 0.f)) continue;
            float w = 1.f;
            if (mis) {
                const float cosl = -glm::dot(l.direction, d);
                w = misWeight(pdf, float(mChoice.probability(i)) * t * t / (cosl * l.area));
            }
            L += l.radiance * w;
        }
        return L;
    }

    // The radiance of the suns with a disc (an angular diameter) that a ray leaving the scene
    // along @p d looks into, weighted as shapeLightsAlong.
    glm::vec3 sunDiscsAlong(const glm::vec3& d, float pdf, bool mis) const {
        glm::vec3 L(0.f);
        for (size_t i = mLights.shapeEnd(); i < mLights.lights().size(); ++i) {
            const LightSet::Light& l = mLights.lights()[i];
            if (!l.isSunDisc() || !(1.0 + double(glm::dot(d, l.direction)) <= l.sunOneMinusCos))
                continue;
            L += l.radiance *
                 (mis ? misWeight(pdf, float(mChoice.probability(i)) / l.sunSolidAngle) : 1.f);
        }
        return L;
    }

    // The same for the sky and a ray leaving a receiver facing @p n along @p d.
    float skyPdf(const glm::vec3& n, const glm::vec3& d) const {
        return float(mChoice.environmentProbability()) * std::max(glm::dot(n, d), 0.f) * kInvPiF;
    }

    // Reflected radiance at @p v from @p samples light samples through its BSDF's @p lobes. The
    // lobes in @p misLobes are also drawn by BSDF-sampled rays that count the emission they
    // meet, so theirs is weighted against that strategy (misWeight); the others take it whole.
    // Those rays are drawn from misLobes and the glass (kGlossyAndDelta, or every lobe), whose
    // share of the lobe choice enters their density: the pdf is taken with the glass's too.
    glm::vec3 lightThroughBsdf(const Vertex& v, Rng& rng, int samples, const PixelSampler* points,
                               uint32_t first, BsdfLobes lobes, BsdfLobes misLobes) {
        glm::vec3 L(0.f);
        const glm::vec3 o = v.x + mRt.epsilon() * v.n;
        for (int s = 0; s < samples; ++s) {
            glm::vec2 u;
            const size_t li = chooseLight(rng, points, first + uint32_t(s), u);
            const float pl = float(mChoice.probability(li));
            LightSample ls;
            if (!sampleLight(o, v.n, li, u, ls) || !(ls.cosx > 0.f)) continue;
            const glm::vec3 wi = v.frame.toLocal(ls.w);
            const glm::vec3 whole =
                v.bsdf.eval(v.wo, wi, TransportMode::Radiance, lobes & ~misLobes);
            glm::vec3 weighted = v.bsdf.eval(v.wo, wi, TransportMode::Radiance, lobes & misLobes);
            if (ls.pdf > 0.f)
                weighted *= misWeight(
                    ls.pdf, v.bsdf.pdf(v.wo, wi, TransportMode::Radiance, misLobes | kLobeDelta));
            L += (whole + weighted) * (ls.contrib / (pl * ls.cosx));
        }
        return L / float(samples);
    }

    // The radiance of the cache at a point of a surface rough enough for it (every Lambert
    // surface): its reflection lobes taken as diffuse (Bsdf::cacheReflectance) times E / pi.
    glm::vec3 cacheRadiance(const glm::vec3& reflectance, const glm::vec3& y, const glm::vec3& n,
                            float footprint) {
        return reflectance * kInvPiF * query(y, n, footprint);
    }

    // The radiance a ray from @p v brings back along a direction drawn from its glossy and
    // glass lobes (@p uLobe, @p u), followed through surfaces too smooth for the cache until
    // one is rough enough for it (Bsdf::roughEnoughForCache) or kGlossyDepth surfaces, and
    // answered there by the cache. With @p lightSampling (gather) the smooth surfaces met on the
    // way add their glossy lobes' direct light, and the emission the rays meet is weighted
    // against that (MIS); without (direct mode, gather rays) the emission is taken whole. The
    // cache's footprints: @p distance along the ray so far (to v) times @p spread, the width of
    // the ray's cone per unit distance (the pixel angle; a gather ray's, gatherFootprint).
    glm::vec3 followGlossy(const Vertex& first, float uLobe, const glm::vec2& u, Rng& rng,
                           bool lightSampling, float distance, float spread) {
        glm::vec3 L(0.f), T(1.f);
        const Vertex* v = &first;
        std::optional<Vertex> next;
        BsdfSample s = v->bsdf.sample(v->wo, uLobe, u, TransportMode::Radiance, kGlossyAndDelta);
        for (int depth = 0; depth < kGlossyDepth && s; ++depth) {
            T *= s.weight;
            if (!(std::max(T.x, std::max(T.y, T.z)) > 0.f)) break;
            const glm::vec3 d = glm::normalize(v->frame.toWorld(s.wi));
            const glm::vec3 side = s.wi.z > 0.f ? v->ng : -v->ng;
            const glm::vec3 o = v->x + mRt.epsilon() * side;
            // A delta lobe's direction is never drawn by light sampling (pdf 0: whole weight).
            const float pdf = s.lobe == BsdfLobe::Delta ? 0.f : s.pdf;
            ++mC.gather;
            const Hit h = mRt.intersect(o, d);
            if (mLights.shapeEnd() > mLights.shapeBegin() || mLights.hasRoundLights())
                L += T * shapeLightsAlong(o, d, h.valid() ? h.t : kInfinity, pdf, lightSampling);
            if (!h.valid()) {
                L += T * mLights.environmentRadiance() *
                     (lightSampling ? misWeight(pdf, skyPdf(side, d)) : 1.f);
                if (mLights.hasSunDiscs()) L += T * sunDiscsAlong(d, pdf, lightSampling);
                break;
            }
            const glm::vec3 ng = mRt.normal(h.triangle);
            const glm::vec3 y = o + h.t * d;
            distance += h.t;
            const Material& m = material(h.triangle);
            const bool front = glm::dot(ng, d) < 0.f;
            const glm::vec3 n = front ? ng : -ng;
            if (front && m.isEmissive())
                L += T * surfaceEmission(mScene, h.triangle, h.u, h.v) *
                     (lightSampling ? misWeight(pdf, areaLightPdf(h.triangle, o, y)) : 1.f);
            const float footprint = distance * spread;
            if (m.isLambert()) {
                const glm::vec3 albedo = surfaceAlbedo(mScene, h.triangle, h.u, h.v);
                L += T * cacheRadiance(albedo, y, n, footprint);
                break;
            }
            next.emplace(vertex(h.triangle, h.u, h.v, y, ng, d));
            v = &*next;
            if (v->bsdf.roughEnoughForCache() || depth + 1 == kGlossyDepth) {
                L += T * cacheRadiance(v->bsdf.cacheReflectance(v->wo.z), y, n, footprint);
                break;
            }
            // Too smooth for the cache: its diffuse layer from the cache, its other lobes by
            // light sampling and a further ray.
            const glm::vec3 diffuse = v->bsdf.diffuseAlbedo() * v->bsdf.diffuseLayerFactor(v->wo.z);
            if (diffuse.x > 0.f || diffuse.y > 0.f || diffuse.z > 0.f)
                L += T * cacheRadiance(diffuse, y, n, footprint);
            if (lightSampling)
                L += T * lightThroughBsdf(*v, rng, 1, nullptr, 0, kLobeGlossy, kLobeGlossy);
            const float ul = rng.uniform();
            const float u1 = rng.uniform();
            const float u2 = rng.uniform();
            s = v->bsdf.sample(v->wo, ul, glm::vec2(u1, u2), TransportMode::Radiance,
                               kGlossyAndDelta);
        }
        return L;
    }

    // Reflected radiance at a primary hit whose material is not Lambert, in direct and gather
    // modes (sample: the shaded sample's index in its pixel).
    glm::vec3 reflectedNonLambert(const Vertex& v, Rng& rng, uint32_t sample, float distance) {
        const glm::vec3 diffuse = v.bsdf.diffuseAlbedo() * v.bsdf.diffuseLayerFactor(v.wo.z);
        const bool hasDiffuse = diffuse.x > 0.f || diffuse.y > 0.f || diffuse.z > 0.f;
        const float footprint = distance * mPixelAngle;
        const glm::vec2 u = mBouncePoints.sample(sample);
        if (mOpt.mode == RenderMode::Direct) {
            // The cache seen directly, and in what the surface reflects sharply.
            if (v.bsdf.roughEnoughForCache())
                return cacheRadiance(v.bsdf.cacheReflectance(v.wo.z), v.x, v.n, footprint);
            glm::vec3 L = followGlossy(v, rng.uniform(), u, rng, false, distance, mPixelAngle);
            if (hasDiffuse) L += cacheRadiance(diffuse, v.x, v.n, footprint);
            return L;
        }
        // Gather: light sampling through every lobe (the diffuse ones whole, the others weighted
        // against the glossy ray), the diffuse layer's indirect light by gather rays into the
        // cache, and one glossy (or glass) ray followed to the cache.
        const uint32_t ls = uint32_t(mOpt.lightSamplesOrDefault()),
                       gs = uint32_t(mOpt.gatherRaysOrDefault());
        glm::vec3 L = lightThroughBsdf(v, rng, mOpt.lightSamplesOrDefault(), &mLightPoints,
                                       sample * ls, kAllLobes, kLobeGlossy);
        if (hasDiffuse) L += diffuse * kInvPiF * gatherIrradiance(v.x, v.n, rng, sample * gs);
        L += followGlossy(v, rng.uniform(), u, rng, true, distance, mPixelAngle);
        return L;
    }

    // Indirect irradiance at x (and the direct light reaching it through glass) from gather
    // rays answered by the cache: mean of albedo(y) E(y)
    // (cosine sampling cancels the cosine and pi). Traces all rays first (prefetching each hit's
    // cache record as it comes), then queries in one timed loop, so the query share of the
    // frame can be reported; the prefetches are outside that loop, so the honest query share
    // is measured by bench/compare against a frame without a cache.
    // Gather ray g takes the pixel's gather point first + g.
    // A hit on a surface that is not Lambert is answered as in the comments below.
    glm::vec3 gatherIrradiance(const glm::vec3& x, const glm::vec3& n, Rng& rng, uint32_t first) {
        const glm::vec3 o = x + mRt.epsilon() * n;
        glm::vec3 followed(0.f);  // pi L of the gather rays followed past a smooth surface
        mGatherHits.clear();
        mW.clear();
        for (int g = 0; g < mOpt.gatherRaysOrDefault(); ++g) {
            const glm::vec2 u = mGatherPoints.sample(first + uint32_t(g));
            const glm::vec3 d = sampleCosineHemisphere(n, u.x, u.y);
            ++mC.gather;
            const Hit h = mRt.intersect(o, d);
            if (!h.valid()) continue;
            const glm::vec3 ng = mRt.normal(h.triangle);
            const glm::vec3 y = o + h.t * d;
            mQuery->prefetch(openvdb::Vec3f(y.x, y.y, y.z));  // overlaps the next ray
            glm::vec3 reflectance = surfaceAlbedo(mScene, h.triangle, h.u, h.v);
            if (!material(h.triangle).isLambert()) {
                // The cache, every reflection lobe taken as diffuse (a gather ray carries the
                // second bounce, where a glossy lobe's shape matters little, and a glossy ray
                // followed to the lights here would bring their caustics as fireflies); a glass
                // is followed through (its diffuse layer, if any, from the cache), the emission
                // met behind it taken whole (no light sampling covers those paths), as radiance:
                // E = pi/N sum L.
                const Vertex v = vertex(h.triangle, h.u, h.v, y, ng, d);
                if (!v.bsdf.hasGlass()) {
                    reflectance = v.bsdf.cacheReflectance(v.wo.z);
                } else {
                    reflectance = v.bsdf.diffuseAlbedo() * v.bsdf.diffuseLayerFactor(v.wo.z);
                    const float ul = rng.uniform();
                    const float u1 = rng.uniform();
                    const float u2 = rng.uniform();
                    followed +=
                        float(kPi) * followGlossy(v, ul, glm::vec2(u1, u2), rng, false, h.t,
                                                  gatherFootprint(1.f, glm::dot(d, n),
                                                                  mOpt.gatherRaysOrDefault()));
                }
            }
            mGatherHits.push_back({y, glm::dot(ng, d) < 0.f ? ng : -ng, reflectance});
            if (mFootprints)
                mW.push_back(gatherFootprint(h.t, glm::dot(d, n), mOpt.gatherRaysOrDefault()));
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
        if (mFootprints)
            mQuery->lookupFiltered(mP.data(), mN.data(), mW.data(), mE.data(), count);
        else
            mQuery->lookupBatch(mP.data(), mN.data(), mE.data(), count);
        mC.querySeconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        mC.queries += count;
        glm::vec3 sum(0.f);
        for (size_t k = 0; k < count; ++k)
            sum += mGatherHits[k].albedo * glm::vec3(mE[k].x(), mE[k].y(), mE[k].z());
        return (sum + followed) / float(mOpt.gatherRaysOrDefault());
    }

    // Reflected radiance at x (on triangle tri at barycentrics hu, hv, geometric normal ng,
    // reached along dir, albedo a) by path tracing with next-event estimation. A Lambert vertex
    // samples the lights and a cosine-distributed bounce, and the emission its bounce meets is
    // not added (light sampling counted it), exactly as before materials had other lobes; any
    // other vertex samples the lights through its BSDF and bounces by it, and the emission (or
    // sky) its bounce meets is added weighted against light sampling (misWeight). The first
    // vertex's light sample and bounce take the pixel's stratified points (index @p sample),
    // deeper ones rng.
    glm::vec3 pathFrom(uint32_t tri, float hu, float hv, glm::vec3 x, glm::vec3 ng, glm::vec3 dir,
                       glm::vec3 a, Rng& rng, uint32_t sample) {
        glm::vec3 L(0.f), T(1.f);
        for (int depth = 0; depth < mOpt.maxDepthOrDefault(); ++depth) {
            const PixelSampler* lightPoints = depth == 0 ? &mLightPoints : nullptr;
            glm::vec2 u;
            if (material(tri).isLambert()) {
                const glm::vec3 n = glm::dot(ng, dir) < 0.f ? ng : -ng;
                L += T * a * kInvPiF * directIrradiance(x, n, rng, 1, lightPoints, sample);
                const float q = std::max(a.x, std::max(a.y, a.z));
                if (q <= 0.f || rng.uniform() >= q) break;
                T *= a / q;
                const glm::vec3 o = x + mRt.epsilon() * n;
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
                ng = mRt.normal(h.triangle);
                x = o + h.t * d;
                a = surfaceAlbedo(mScene, h.triangle, h.u, h.v);
                tri = h.triangle;
                hu = h.u;
                hv = h.v;
                dir = d;
                continue;
            }
            const Vertex v = vertex(tri, hu, hv, x, ng, dir);
            L += T * lightThroughBsdf(v, rng, 1, lightPoints, sample, kAllLobes, kAllLobes);
            if (depth == 0) {
                u = mBouncePoints.sample(sample);
            } else {
                u.x = rng.uniform();
                u.y = rng.uniform();
            }
            const BsdfSample s = v.bsdf.sample(v.wo, rng.uniform(), u, TransportMode::Radiance);
            if (!s) break;
            // Russian roulette on the sample's weight (about 1 on average for an energy-keeping
            // BSDF; one sample's may exceed it), past the 1 / eta^2 of a refraction
            // (BsdfSample::eta).
            const float q = std::min(
                1.f, std::max(s.weight.x, std::max(s.weight.y, s.weight.z)) * s.eta * s.eta);
            if (!(q > 0.f) || rng.uniform() >= q) break;
            T *= s.weight / q;
            const glm::vec3 d = glm::normalize(v.frame.toWorld(s.wi));
            const glm::vec3 side = s.wi.z > 0.f ? v.ng : -v.ng;
            const glm::vec3 o = x + mRt.epsilon() * side;
            const float pdf = s.lobe == BsdfLobe::Delta ? 0.f : s.pdf;
            ++mC.path;
            const Hit h = mRt.intersect(o, d);
            if (mLights.shapeEnd() > mLights.shapeBegin() || mLights.hasRoundLights())
                L += T * shapeLightsAlong(o, d, h.valid() ? h.t : kInfinity, pdf, true);
            if (!h.valid()) {
                L += T * mLights.environmentRadiance() * misWeight(pdf, skyPdf(side, d));
                if (mLights.hasSunDiscs()) L += T * sunDiscsAlong(d, pdf, true);
                break;
            }
            ng = mRt.normal(h.triangle);
            x = o + h.t * d;
            const Material& m = material(h.triangle);
            if (glm::dot(ng, d) < 0.f && m.isEmissive())
                L += T * surfaceEmission(mScene, h.triangle, h.u, h.v) *
                     misWeight(pdf, areaLightPdf(h.triangle, o, x));
            a = surfaceAlbedo(mScene, h.triangle, h.u, h.v);
            tri = h.triangle;
            hu = h.u;
            hv = h.v;
            dir = d;
        }
        return L;
    }

    struct GatherHit {
        glm::vec3 p, n, albedo;
    };
    const EmbreeScene& mRt;
    const Scene& mScene;
    const LightSet& mLights;
    const LightChoice& mChoice;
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
    if (!cache)
        return renderImage(rt, lights, static_cast<const IrradianceSource*>(nullptr), camera, o,
                           stats, progress);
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
    LightChoice choice(lights);
    const size_t groups =
        (lights.roundBegin() > 0 ? 1 : 0) + lights.lights().size() - lights.roundBegin();
    if (groups > 1) {
        // The groups' light on a 32 x 24 grid of the frame's primary hits (deterministic).
        Counters probeCounters;
        Shader probe(rt, lights, choice, cache, o, camera.pixelAngle(), probeCounters);
        std::vector<double> light(1 + lights.lights().size(), 0.0);
        double triangleShare = 0.0;  // once, not per grid point: a mesh may hold many emitters
        for (size_t i = 0; i < lights.roundBegin(); ++i) triangleShare += lights.probability(i);
        for (int j = 0; j < 24; ++j)
            for (int i = 0; i < 32; ++i)
                probe.measureLights(eye,
                                    camera.ray((float(i) + 0.5f) * float(o.width) / 32.f,
                                               (float(j) + 0.5f) * float(o.height) / 24.f),
                                    triangleShare, light);
        choice.reweight(light);
    }
    tbb::parallel_for(0, o.height, [&](int y) {
        Counters& c = rowCounters[size_t(y)];
        Shader shader(rt, lights, choice, cache, o, camera.pixelAngle(), c);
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
