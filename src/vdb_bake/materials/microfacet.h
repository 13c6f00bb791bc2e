// The GGX (Trowbridge-Reitz) microfacet distribution and the Fresnel terms the BSDF
// (materials/bsdf.h) is built from, in a local shading frame whose z axis is the shading normal.
//
// Materials layer (util -> scene -> materials -> cache -> ...): pure functions of directions and
// parameters, nothing about scenes, voxels or photons.
//
// GGX: isotropic D(h) = alpha^2 / (pi ((alpha^2 - 1) cos^2 theta_h + 1)^2), normalised so that
// the integral of D(h) cos theta_h over the hemisphere is 1; Smith Lambda(w) = (sqrt(1 + alpha^2
// tan^2 theta) - 1) / 2; the height-correlated masking-shadowing G2 = 1 / (1 + Lambda(wo) +
// Lambda(wi)) (Heitz 2014, "Understanding the masking-shadowing function", eq. 99); visible
// normals sampled as in Heitz 2018, "Sampling the GGX distribution of visible normals" (JCGT 7(4)).
// These are the same formulas as pbrt-v4's TrowbridgeReitzDistribution and Cycles'
// bsdf_microfacet.h (read there, written here from the papers).
#pragma once

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace vdb_bake {

/// Smallest GGX alpha the lobes use: a roughness-0 surface is evaluated as this (a very sharp
/// but finite lobe; pbrt-v4 clamps to 1e-4 likewise) instead of as a mirror delta.
inline constexpr float kMinGgxAlpha = 1e-3f;

/// GGX alpha of a perceptual @p roughness in [0, 1]: roughness^2 (Disney, Cycles, glTF),
/// at least kMinGgxAlpha.
float ggxAlpha(float roughness);

/// The GGX normal distribution D(h) for a unit half vector @p h (local frame, z = normal); 0 for
/// h below the surface.
float ggxD(float alpha, const glm::vec3& h);

/// Smith's Lambda(w) for GGX.
float ggxLambda(float alpha, const glm::vec3& w);

/// Smith masking G1(w) = 1 / (1 + Lambda(w)).
float ggxG1(float alpha, const glm::vec3& w);

/// Height-correlated masking-shadowing G2(wo, wi) = 1 / (1 + Lambda(wo) + Lambda(wi)).
float ggxG2(float alpha, const glm::vec3& wo, const glm::vec3& wi);

/// A microfacet normal sampled from the distribution of normals visible from @p wo (wo.z > 0),
/// D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z (Heitz 2018), from @p u in [0, 1)^2.
glm::vec3 sampleGgxVisibleNormal(float alpha, const glm::vec3& wo, const glm::vec2& u);

/// Density (per solid angle of wi) of the reflected direction wi = reflect(wo, h) when h is drawn
/// by sampleGgxVisibleNormal: D_wo(h) / (4 wo.h) = G1(wo) D(h) / (4 wo.z). Both on the upper side.
float ggxReflectionPdf(float alpha, const glm::vec3& wo, const glm::vec3& wi);

/// Schlick's Fresnel approximation F0 + (1 - F0)(1 - cos)^5, per channel.
glm::vec3 fresnelSchlick(const glm::vec3& f0, float cosTheta);

/// Normal-incidence reflectance of a dielectric interface of index of refraction @p ior against
/// vacuum: ((ior - 1) / (ior + 1))^2.
float dielectricF0(float ior);

/// Exact (unpolarised) dielectric Fresnel reflectance for light meeting the interface at
/// @p cosThetaI (> 0: from outside, the side the normal points to; < 0: from inside), @p eta the
/// inside's index of refraction over the outside's. 1 under total internal reflection.
float fresnelDielectric(float cosThetaI, float eta);

/// Directional albedo of the single-scattering GGX reflection lobe without Fresnel, split as in
/// the split-sum of Karis 2013: with Schlick's Fresnel of normal reflectance F0 the lobe's
/// albedo at cos theta_o is F0 * scale + bias (scale = E1 - Es, bias = Es, E1 = integral of
/// D G2 / (4 cos theta_o), Es the same weighted by (1 - wo.h)^5).
struct GgxAlbedo {
    float scale = 0.f, bias = 0.f;
    glm::vec3 operator()(const glm::vec3& f0) const { return f0 * scale + glm::vec3(bias); }
    float operator()(float f0) const { return f0 * scale + bias; }
};

/// Grid of the albedo table (ggxAlbedo): kGgxAlbedoTableSize nodes in perceptual roughness and in
/// cos theta_o, each spanning [0, 1]; every node is integrated with kGgxAlbedoTableSamples^2
/// stratified visible-normal samples.
inline constexpr int kGgxAlbedoTableSize = 32;
inline constexpr int kGgxAlbedoTableSamples = 64;

/// The albedo of the GGX lobe of perceptual @p roughness at @p cosThetaO (bilinear in a table
/// computed once, on first use, by deterministic quadrature: ggxAlbedoIntegral at each node).
GgxAlbedo ggxAlbedo(float roughness, float cosThetaO);

/// Cosine-weighted mean of the white (F = 1) lobe's albedo over directions,
/// E_avg(roughness) = 2 * integral over mu of E(roughness, mu) mu (E = ggxAlbedo's scale + bias),
/// from the same table (256 midpoint nodes in mu, linear in roughness between 32 nodes): the
/// multiple-scattering compensation's term (Kulla & Conty 2017; Cycles' ggx_Eavg).
float ggxAlbedoAverage(float roughness);

/// The same integral computed directly with @p samples^2 stratified visible-normal samples (the
/// table's node values; exposed for the tests).
GgxAlbedo ggxAlbedoIntegral(float roughness, float cosThetaO, int samples);

}  // namespace vdb_bake
