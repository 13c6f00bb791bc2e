#include "vdb_bake/materials/bsdf.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "vdb_bake/materials/microfacet.h"
#include "vdb_bake/util/constants.h"

namespace vdb_bake {

namespace {

float bsdfChannelMean(const glm::vec3& v) {
    return (v.x + v.y + v.z) * (1.f / 3.f);
}

// Mirror of @p w across the tangent plane when @p side < 0: the reflection lobes are two-sided,
// so they are evaluated with wo moved to the upper hemisphere.
glm::vec3 bsdfToUpper(const glm::vec3& w, float side) {
    return side < 0.f ? glm::vec3(w.x, w.y, -w.z) : w;
}

}  // namespace

Bsdf::Bsdf(const Material& material, const glm::vec3& baseColour, float metallic, float roughness)
    : mBase(glm::clamp(baseColour, 0.f, 1.f)) {
    mLambert = material.isLambert();
    mMetal = metallic;
    mLayer = (1.f - metallic) * (1.f - material.transmission);
    mGlass = (1.f - metallic) * material.transmission;
    // A Lambert material's diffuse reflectance is its base colour, bit for bit.
    mDiffuse = mLambert ? mBase : mBase * mLayer;
    mGlassTint = glm::sqrt(mBase);
    mSpecularF0 = std::min(1.f, 2.f * material.specular * dielectricF0(material.ior));
    mRoughness = roughness;
    mAlpha = ggxAlpha(roughness);
    mIor = material.ior;
    // Multiple scattering (header): F_ms from the lobes' mean Schlick Fresnel and E_avg.
    if (!mLambert && (mMetal > 0.f || mSpecularF0 > 0.f)) {
        const float eAvg = ggxAlbedoAverage(mRoughness);
        const auto fms = [eAvg](float f0) {
            const float fAvg = f0 + (1.f - f0) * (1.f / 21.f);
            return fAvg * eAvg / (1.f - fAvg * (1.f - eAvg));
        };
        mMetalFms = glm::vec3(fms(mBase.x), fms(mBase.y), fms(mBase.z));
        mSpecularFms = fms(mSpecularF0);
    }
}

namespace {

// (1 - E) / E of the white single-scattering lobe at mu: the share multiple scattering adds.
float missingEnergy(float roughness, float mu) {
    const float e = std::max(ggxAlbedo(roughness, mu)(1.f), 1e-4f);
    return (1.f - e) / e;
}

}  // namespace

glm::vec3 Bsdf::metalScale(float mu) const {
    return glm::vec3(1.f) + mMetalFms * missingEnergy(mRoughness, mu);
}

float Bsdf::specularScale(float mu) const {
    return 1.f + mSpecularFms * missingEnergy(mRoughness, mu);
}

glm::vec3 Bsdf::glossyFresnel(float cosThetaH, float muEye) const {
    glm::vec3 f(0.f);
    if (mMetal > 0.f) f += mMetal * fresnelSchlick(mBase, cosThetaH) * metalScale(muEye);
    if (mSpecularF0 > 0.f && mLayer > 0.f)
        f += mLayer * fresnelSchlick(glm::vec3(mSpecularF0), cosThetaH) * specularScale(muEye);
    return f;
}

float Bsdf::diffuseLayerFactor(float cosTheta) const {
    if (!(mSpecularF0 > 0.f)) return 1.f;
    const float mu = std::abs(cosTheta);
    const float e = ggxAlbedo(mRoughness, mu)(mSpecularF0) * specularScale(mu);
    return std::clamp(1.f - e, 0.f, 1.f);
}

glm::vec3 Bsdf::glossyAlbedo(float cosThetaO) const {
    const float mu = std::abs(cosThetaO);
    const GgxAlbedo a = ggxAlbedo(mRoughness, mu);
    glm::vec3 e(0.f);
    if (mMetal > 0.f) e += mMetal * a(mBase) * metalScale(mu);
    if (mSpecularF0 > 0.f && mLayer > 0.f)
        e += glm::vec3(mLayer * a(mSpecularF0) * specularScale(mu));
    return e;
}

bool Bsdf::roughEnoughForCache() const {
    if (mGlass > 0.f) return false;
    return !hasGlossy() || mRoughness >= kCacheRoughnessThreshold;
}

glm::vec3 Bsdf::cacheReflectance(float cosThetaO) const {
    if (mLambert) return mBase;
    return mDiffuse * diffuseLayerFactor(cosThetaO) + glossyAlbedo(cosThetaO);
}

Bsdf::LobeProbabilities Bsdf::lobeProbabilities(const glm::vec3& wo, BsdfLobes lobes) const {
    LobeProbabilities p;
    if (mLambert) {
        if (lobes & kLobeDiffuse) p.diffuse = 1.f;
        return p;
    }
    const float mu = std::abs(wo.z);
    float d = (lobes & kLobeDiffuse) ? bsdfChannelMean(mDiffuse) * diffuseLayerFactor(mu) : 0.f;
    float g = (lobes & kLobeGlossy) ? bsdfChannelMean(glossyAlbedo(mu)) : 0.f;
    float t = 0.f;
    if (mGlass > 0.f && (lobes & kLobeDelta)) {
        const float f = fresnelDielectric(wo.z, mIor);
        t = mGlass * (f + (1.f - f) * bsdfChannelMean(mGlassTint));
    }
    const float sum = d + g + t;
    if (!(sum > 0.f)) return LobeProbabilities{};
    p.diffuse = d / sum;
    p.glossy = g / sum;
    p.glass = t / sum;
    return p;
}

glm::vec3 Bsdf::evalDiffuse(const glm::vec3& wo, const glm::vec3& wi, TransportMode mode) const {
    // The exact Lambert expression of a diffuse-only material (its render stays bit-identical).
    if (mLambert) return mBase * kInvPiF * std::abs(wi.z);
    // The layer factor is taken at the direction towards the eye: wo for radiance, wi for the
    // adjoint (photons).
    const float towardsEye = mode == TransportMode::Radiance ? wo.z : wi.z;
    return mDiffuse * (kInvPiF * diffuseLayerFactor(towardsEye) * std::abs(wi.z));
}

glm::vec3 Bsdf::evalGlossy(const glm::vec3& wo, const glm::vec3& wi, TransportMode mode) const {
    // wo and wi on the upper side. f cos theta_i = F(wo.h) D(h) G2 / (4 cos theta_o).
    if (!(wo.z > 0.f) || !(wi.z > 0.f)) return glm::vec3(0.f);
    const glm::vec3 sum = wo + wi;
    const float len = glm::length(sum);
    if (!(len > 0.f)) return glm::vec3(0.f);
    const glm::vec3 h = sum / len;
    const float d = ggxD(mAlpha, h);
    if (!(d > 0.f)) return glm::vec3(0.f);
    const float muEye = mode == TransportMode::Radiance ? wo.z : wi.z;
    return glossyFresnel(glm::dot(wo, h), muEye) * (d * ggxG2(mAlpha, wo, wi) / (4.f * wo.z));
}

glm::vec3 Bsdf::eval(const glm::vec3& wo, const glm::vec3& wi, TransportMode mode,
                     BsdfLobes lobes) const {
    if (!(wo.z * wi.z > 0.f)) return glm::vec3(0.f);  // only the glass transmits, and it is delta
    glm::vec3 f(0.f);
    if ((mLambert || mLayer > 0.f) && (lobes & kLobeDiffuse)) f += evalDiffuse(wo, wi, mode);
    if (hasGlossy() && (lobes & kLobeGlossy))
        f += evalGlossy(bsdfToUpper(wo, wo.z), bsdfToUpper(wi, wo.z), mode);
    return f;
}

float Bsdf::pdf(const glm::vec3& wo, const glm::vec3& wi, TransportMode, BsdfLobes lobes) const {
    if (!(wo.z * wi.z > 0.f)) return 0.f;
    const LobeProbabilities p = lobeProbabilities(wo, lobes);
    float density = 0.f;
    if (p.diffuse > 0.f) density += p.diffuse * std::abs(wi.z) * kInvPiF;
    if (p.glossy > 0.f)
        density +=
            p.glossy * ggxReflectionPdf(mAlpha, bsdfToUpper(wo, wo.z), bsdfToUpper(wi, wo.z));
    return density;
}

BsdfSample Bsdf::sampleGlass(const glm::vec3& wo, float u, float pGlass, TransportMode mode) const {
    BsdfSample s;
    s.lobe = BsdfLobe::Delta;
    const float f = fresnelDielectric(wo.z, mIor);
    // Reflect with probability F, refract with 1 - F: the weight is then the lobe's tint alone.
    if (u < f) {
        s.wi = glm::vec3(-wo.x, -wo.y, wo.z);
        s.pdf = pGlass * f;
        s.weight = glm::vec3(mGlass / pGlass);
        return s;
    }
    // eta: index of the side wi goes into over the side wo is on.
    const float eta = wo.z > 0.f ? mIor : 1.f / mIor;
    const float cosI = std::abs(wo.z);
    const float sin2T = (1.f - cosI * cosI) / (eta * eta);
    const float cosT = std::sqrt(std::max(0.f, 1.f - sin2T));  // sin2T < 1: F < 1 here
    const float side = wo.z > 0.f ? 1.f : -1.f;
    s.wi = glm::normalize(-wo / eta + glm::vec3(0.f, 0.f, side * (cosI / eta - cosT)));
    s.transmitted = true;
    s.eta = eta;
    s.pdf = pGlass * (1.f - f);
    // Radiance is compressed by eta^2 entering a denser medium (Veach 1997, 5.2); importance not.
    const float scale = mode == TransportMode::Radiance ? 1.f / (eta * eta) : 1.f;
    s.weight = mGlassTint * (mGlass * scale / pGlass);
    return s;
}

BsdfSample Bsdf::sample(const glm::vec3& wo, float uLobe, const glm::vec2& u, TransportMode mode,
                        BsdfLobes lobes) const {
    BsdfSample s;
    if (wo.z == 0.f) return s;
    const LobeProbabilities p = lobeProbabilities(wo, lobes);
    if (uLobe >= p.diffuse + p.glossy) {
        if (!(p.glass > 0.f)) return s;
        // Reuse the lobe variable, rescaled to [0, 1), to pick reflection or refraction.
        const float uGlass = std::min((uLobe - p.diffuse - p.glossy) / p.glass, 0.99999994f);
        return sampleGlass(wo, uGlass, p.glass, mode);
    }
    const float side = wo.z > 0.f ? 1.f : -1.f;
    glm::vec3 wi;
    if (uLobe < p.diffuse) {
        // Cosine-weighted hemisphere on wo's side.
        const float r = std::sqrt(u.x);
        const float phi = float(2.0 * kPi) * u.y;
        wi = glm::vec3(r * std::cos(phi), r * std::sin(phi),
                       side * std::sqrt(std::max(0.f, 1.f - u.x)));
        s.lobe = BsdfLobe::Diffuse;
    } else {
        const glm::vec3 woUp = bsdfToUpper(wo, side);
        const glm::vec3 h = sampleGgxVisibleNormal(mAlpha, woUp, u);
        const glm::vec3 wiUp = 2.f * glm::dot(woUp, h) * h - woUp;
        if (!(wiUp.z > 0.f)) return s;  // reflected below the surface: no sample
        wi = bsdfToUpper(wiUp, side);
        s.lobe = BsdfLobe::Glossy;
    }
    const float density = pdf(wo, wi, mode, lobes);
    if (!(density > 0.f)) return BsdfSample{};
    s.wi = wi;
    s.pdf = density;
    s.weight = eval(wo, wi, mode, lobes) / density;
    return s;
}

}  // namespace vdb_bake
