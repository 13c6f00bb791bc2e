// The surface scattering model of a Material (scene/scene.h): one Principled-style BSDF of
// four lobes, evaluated, sampled and given its density in a local shading frame (z = the
// surface's normal: its geometric normal, vdb_bake having no shading normals; materials/frame.h
// builds it), in the style of pbrt-v4's BxDFs and Mitsuba's BSDFs.
//
// Materials layer (util -> scene -> materials -> cache -> ...). The photon tracer, the gather and
// path mode are to ask this class and never read roughness or metallic themselves.
//
// The lobes, for base colour C, metallic m, transmission t, perceptual roughness r (GGX alpha =
// r^2), specular level s and index of refraction n:
//   metal     weight m:              GGX reflection, Schlick Fresnel with F0 = C;
//   glass     weight (1-m) t:        a smooth dielectric of index n: exact Fresnel reflection
//                                    (untinted) and refraction (tinted by sqrt(C), as Cycles);
//   specular  weight (1-m)(1-t):     GGX reflection, Schlick Fresnel with F0 = min(1, 2 s F0(n)),
//                                    F0(n) = ((n-1)/(n+1))^2; absent when s = 0 or n = 1;
//   diffuse   weight (1-m)(1-t):     Lambert C / pi, times (1 - E_spec(wo)), E_spec the specular
//                                    layer's directional albedo at wo (microfacet.h's table): the
//                                    energy the specular layer reflects is taken out of the
//                                    diffuse below it, as Cycles' Principled v2 does
//                                    (closure_layering_weight), so diffuse + specular <= 1.
// With m = t = s = 0 (every material before these parameters existed) it is exactly Lambert:
// eval = C / pi * |cos theta_i|.
//
// Sides: the reflection lobes are two-sided (every surface is, for shading): wi reflects on wo's
// side of the surface, whichever it is. The glass is not: z points outside, so wo.z > 0 enters
// the material (relative index n) and wo.z < 0 leaves it (1/n).
//
// Transport mode: wo is the direction the path came from, wi the one it goes to. In Radiance
// mode (camera paths) wo points towards the eye; in Importance mode (photons) it points back
// towards the light, and eval is the adjoint f*(wo, wi) = f(wi, wo): the diffuse layer's
// (1 - E_spec) is taken at wi instead of wo, and refraction does not carry the 1/eta^2 of
// radiance (Veach 1997, ch. 5; pbrt-v4's TransportMode).
//
// Where this differs from Cycles' Principled BSDF (v2, Blender 4.x, kernel/svm/closure.h and
// closure/bsdf_microfacet.h):
//   - Fresnel: Schlick's for both GGX lobes. Cycles uses the exact dielectric Fresnel remapped to
//     [F0, 1] for the specular layer and the F82-tint model (specular tint) for metals.
//   - Multiple scattering: compensated as Cycles' Multiscatter GGX (its Principled default)
//     does (microfacet_ggx_preserve_energy, Kulla & Conty 2017): each GGX lobe is scaled by
//     1 + F_ms (1 - E(mu)) / E(mu), E the white lobe's single-scattering albedo at the direction
//     to the eye, F_ms = F_avg E_avg / (1 - F_avg (1 - E_avg)), F_avg the lobe's mean Fresnel
//     (Schlick's: F0 + (1 - F0) / 21; Cycles takes F82-tint's for metals). A white rough metal
//     then reflects all it receives at every angle. Like Cycles' this scale is taken at the
//     eye's side only, so the lobes are not reciprocal: eval in Importance mode is the adjoint.
//   - Glass is smooth whatever the roughness (Cycles: rough GGX glass) and never thin-walled.
//   - Not modelled: coat, sheen, subsurface, anisotropy, alpha, specular tint, diffuse roughness
//     (Oren-Nayar), thin film.
#pragma once

#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake {

/// Which quantity a path carries (pbrt-v4's TransportMode): Radiance from the camera, Importance
/// (the adjoint) from a light, as photons.
enum class TransportMode : uint8_t { Radiance, Importance };

/// The kind of lobe a sample came from.
enum class BsdfLobe : uint8_t {
    None,     ///< no sample (zero BSDF, or the direction fell below the surface)
    Diffuse,  ///< the Lambert layer
    Glossy,   ///< a GGX lobe (metal or specular)
    Delta,    ///< the smooth glass: a single direction, pdf is a discrete probability
};

/// Which lobes a call of Bsdf::eval, pdf or sample takes (a bit set of BsdfLobe kinds). The
/// final gather answers the diffuse layer from the cache and follows only the others
/// (kGlossyAndDelta); photons and path mode take them all.
using BsdfLobes = unsigned;
inline constexpr BsdfLobes kLobeDiffuse = 1u, kLobeGlossy = 2u, kLobeDelta = 4u;
inline constexpr BsdfLobes kAllLobes = kLobeDiffuse | kLobeGlossy | kLobeDelta;
inline constexpr BsdfLobes kGlossyAndDelta = kLobeGlossy | kLobeDelta;

/// One sampled direction (Bsdf::sample).
struct BsdfSample {
    glm::vec3 wi{0.f};  ///< local frame, unit
    /// f |cos theta_i| / pdf per channel (the requested lobes' f for a non-delta wi)
    glm::vec3 weight{0.f};
    float pdf = 0.f;  ///< per solid angle (all non-delta lobes); a probability for Delta
    BsdfLobe lobe = BsdfLobe::None;
    bool transmitted = false;  ///< wi is on the other side of the surface from wo
    /// Refracted: the index of the side wi goes into over wo's side (else 1). Radiance mode's
    /// weight carries 1 / eta^2; Russian roulette should look past it (pbrt-v4's etaScale), or
    /// a path entering glass would be cut for a scale its leaving undoes.
    float eta = 1.f;
    explicit operator bool() const { return lobe != BsdfLobe::None; }
};

/// Roughness at and above which a surface is "rough enough for the cache": a glossy path
/// that reaches it takes the cache's diffuse answer there instead of
/// following the BSDF further. At roughness 0.75 (alpha 0.56) the GGX D falls only to 0.42 of its
/// peak 30 degrees from the normal, so the lobe is wide enough that its reflection is close to
/// the cache's angle-averaged answer. Chosen by that criterion, not yet tuned against renders.
inline constexpr float kCacheRoughnessThreshold = 0.75f;

/// The BSDF of one Material at one point.
class Bsdf {
public:
    /// @p baseColour: the material's albedo at the point (Material::albedo x its texture), each
    /// channel in [0, 1].
    Bsdf(const Material& material, const glm::vec3& baseColour)
        : Bsdf(material, baseColour, material.metallic, material.roughness) {}
    explicit Bsdf(const Material& material) : Bsdf(material, material.albedo) {}
    /// At a point of a material with a metallic-roughness map: @p metallic, @p roughness in
    /// [0, 1] are the point's (surfaceMetallicRoughness, scene/texture.h) in place of the
    /// material's. The lobes present are the material's: a Lambert material stays Lambert.
    Bsdf(const Material& material, const glm::vec3& baseColour, float metallic, float roughness);

    /// f(wo, wi) |cos theta_i| per channel, the non-delta lobes only (the glass contributes 0).
    /// @p wo, @p wi unit, local frame.
    /// @p lobes: only these lobes' f (the others count as zero).
    glm::vec3 eval(const glm::vec3& wo, const glm::vec3& wi,
                   TransportMode mode = TransportMode::Radiance, BsdfLobes lobes = kAllLobes) const;

    /// Density per solid angle with which sample() draws @p wi from @p wo (non-delta lobes);
    /// it integrates to at most 1 over the sphere (less by the glass's share and by the GGX
    /// directions reflected below the surface).
    /// @p lobes: the density of sample() called with the same lobes (the others never drawn;
    /// the lobe choice renormalised over these).
    float pdf(const glm::vec3& wo, const glm::vec3& wi,
              TransportMode mode = TransportMode::Radiance, BsdfLobes lobes = kAllLobes) const;

    /// Draws wi from @p wo: @p uLobe in [0, 1) picks the lobe (with probability close to its
    /// share of the albedo at wo), @p u in [0, 1)^2 the direction. A non-delta sample's weight is
    /// eval / pdf of all non-delta lobes (one-sample MIS, balance heuristic).
    /// @p lobes: draw from these lobes only (weight = their eval / their pdf).
    BsdfSample sample(const glm::vec3& wo, float uLobe, const glm::vec2& u,
                      TransportMode mode = TransportMode::Radiance,
                      BsdfLobes lobes = kAllLobes) const;

    /// Reflectance of the diffuse layer, (1 - m)(1 - t) C: what the cache's radiance is
    /// multiplied by (exactly Material::albedo for a Lambert material). Its directional albedo
    /// at wo is this times diffuseLayerFactor(wo).
    glm::vec3 diffuseAlbedo() const { return mDiffuse; }

    /// 1 - E_spec(|cos theta|): the share of light the specular layer leaves to the diffuse one,
    /// for the direction to the eye (Radiance mode) or of the scattered photon (Importance mode).
    /// 1 when there is no specular layer.
    float diffuseLayerFactor(float cosTheta) const;

    /// Directional albedo of the GGX lobes (metal + specular) at @p cosThetaO, from the table.
    glm::vec3 glossyAlbedo(float cosThetaO) const;

    /// Hemispherical-directional reflectance at @p cosThetaO of the reflection lobes (diffuse
    /// layer x its factor + GGX lobes): what a surface "rough enough for the cache" reflects of
    /// the cache's irradiance E, as radiance cacheReflectance / pi x E (every reflection lobe
    /// taken as if it were diffuse). Exactly Material::albedo for a Lambert material.
    glm::vec3 cacheReflectance(float cosThetaO) const;

    /// True when photons are splatted where they land on this surface: every one but a pure
    /// glass (metallic 0, transmission 1), whose light the photon carries on, and on which a
    /// kernel would spill it onto the surfaces nearby. A metal keeps its irradiance for the
    /// gather rays that meet it (the render answers them by cacheReflectance).
    bool keepsIrradiance() const { return !(mGlass >= 1.f); }

    /// True when the material has a glass lobe: a gather ray that meets it is followed through
    /// (render.cpp), not answered by the cache.
    bool hasGlass() const { return mGlass > 0.f; }

    /// True when only the Lambert layer scatters (Material::isLambert()).
    bool isLambert() const { return mLambert; }

    /// True when the surface may be answered by the cache: no glass, and either no GGX lobe or
    /// roughness >= kCacheRoughnessThreshold.
    bool roughEnoughForCache() const;

private:
    struct LobeProbabilities {
        float diffuse = 0.f, glossy = 0.f, glass = 0.f;
    };
    LobeProbabilities lobeProbabilities(const glm::vec3& wo, BsdfLobes lobes) const;
    // The lobes' multiple-scattering scale at |cos theta| = @p mu towards the eye (metal: per
    // channel; specular layer: one value).
    glm::vec3 metalScale(float mu) const;
    float specularScale(float mu) const;
    glm::vec3 glossyFresnel(float cosThetaH, float muEye) const;
    bool hasGlossy() const { return mMetal > 0.f || (mSpecularF0 > 0.f && mLayer > 0.f); }
    glm::vec3 evalDiffuse(const glm::vec3& wo, const glm::vec3& wi, TransportMode mode) const;
    glm::vec3 evalGlossy(const glm::vec3& wo, const glm::vec3& wi, TransportMode mode) const;
    BsdfSample sampleGlass(const glm::vec3& wo, float u, float pGlass, TransportMode mode) const;

    glm::vec3 mBase{0.f};
    glm::vec3 mDiffuse{0.f};    // (1-m)(1-t) C
    glm::vec3 mGlassTint{0.f};  // sqrt(C)
    float mMetal = 0.f;         // m
    float mLayer = 0.f;         // (1-m)(1-t): the specular layer's and the diffuse's weight
    float mGlass = 0.f;         // (1-m) t
    float mSpecularF0 = 0.f;    // min(1, 2 s F0(n)); 0 = no specular layer
    glm::vec3 mMetalFms{0.f};   // F_ms of the metal lobe (multiple scattering)
    float mSpecularFms = 0.f;   // F_ms of the specular layer
    float mRoughness = 0.f;
    float mAlpha = 0.f;
    float mIor = 1.f;
    bool mLambert = true;
};

}  // namespace vdb_bake
