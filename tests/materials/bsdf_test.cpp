// Tests of the surface model (materials/bsdf.h, materials/microfacet.h) and the material
// parameters' range checks (scene/import.h validateMaterial).
//
// Tolerances. Every comparison of two numerical answers uses a tolerance made of the error
// estimates of the two methods, computed in the test before the comparison:
//   - a deterministic quadrature Q_n (midpoint rule on an n x n grid) has its error estimated by
//     |Q_n - Q_{n/2}|; twice that is the bound used (the rule converges as 1/n^2 for a smooth
//     integrand, where the error of Q_n is about a third of the difference, and as 1/n across the
//     horizon's cut, where it is about the difference itself);
//   - a Monte-Carlo mean of M samples has standard error sigma = s / sqrt(M) from the samples'
//     own variance; 5 sigma is used (a false failure once in ~3.5 million runs);
//   - float evaluation: relative 1e-5 (a few dozen float operations, each 6e-8 relative).
// The chi-square tests use the 1e-4 significance level of the chi-square distribution (its
// quantile from the Wilson-Hilferty approximation).
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "vdb_bake/materials/bsdf.h"
#include "vdb_bake/materials/frame.h"
#include "vdb_bake/materials/microfacet.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/scene_arrays.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

constexpr double kPiD = 3.14159265358979323846;

glm::vec3 dirFromAngles(double thetaDeg, double phiDeg) {
    const double t = thetaDeg * kPiD / 180.0, p = phiDeg * kPiD / 180.0;
    return glm::vec3(float(std::sin(t) * std::cos(p)), float(std::sin(t) * std::sin(p)),
                     float(std::cos(t)));
}

double mean3(const glm::vec3& v) { return (double(v.x) + double(v.y) + double(v.z)) / 3.0; }

// Integral over wi on wo's side (wo.z > 0) of g(wi), by the midpoint rule on an n x n grid of
// (u1, u2) mapped to spherical coordinates about wo's mirror direction, theta = pi u1^2 and
// phi = 2 pi u2 (the nodes crowd near the mirror direction, where a GGX lobe peaks;
// dw = sin theta dtheta dphi = sin theta 2 pi u1 du1 2 pi du2). The domain is cut at the
// horizon: eval() carries |cos theta_i| and vanishes there (the rule stays second order), pdf()
// does not (first order there; the doubled difference of integrateWithError covers both).
template <class G>
double integrateOverWi(const glm::vec3& wo, int n, const G& g) {
    const glm::dvec3 r(-wo.x, -wo.y, wo.z);
    const glm::dvec3 t1 = std::abs(r.z) < 0.999 ? glm::normalize(glm::cross(glm::dvec3(0, 0, 1), r))
                                                : glm::dvec3(1, 0, 0);
    const glm::dvec3 t2 = glm::cross(r, t1);
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const double u1 = (i + 0.5) / n;
        const double theta = kPiD * u1 * u1;
        const double jac = std::sin(theta) * 2.0 * kPiD * u1 * kPiD * 2.0;
        for (int j = 0; j < n; ++j) {
            const double phi = 2.0 * kPiD * (j + 0.5) / n;
            const glm::dvec3 wi = std::sin(theta) * (std::cos(phi) * t1 + std::sin(phi) * t2) +
                                  std::cos(theta) * r;
            if (wi.z <= 0.0) continue;
            sum += g(glm::vec3(wi)) * jac;
        }
    }
    return sum / (double(n) * n);
}

struct Quadrature {
    double value = 0.0, error = 0.0;
};

template <class G>
Quadrature integrateWithError(const glm::vec3& wo, int n, const G& g) {
    const double fine = integrateOverWi(wo, n, g);
    const double coarse = integrateOverWi(wo, n / 2, g);
    return Quadrature{fine, 2.0 * std::abs(fine - coarse)};
}

struct MonteCarlo {
    double mean = 0.0, sigma = 0.0;  // mean and its standard error
    double validFraction = 0.0;      // share of the samples that returned a direction
};

float uniform01(std::mt19937& rng) {
    // std::uniform_real_distribution<float> may round up to 1; keep every sample in [0, 1).
    return std::min(std::uniform_real_distribution<float>(0.f, 1.f)(rng), 0.99999994f);
}

// Mean of the channel-mean sample weight over @p m samples of @p bsdf at @p wo.
MonteCarlo sampleWeights(const Bsdf& bsdf, const glm::vec3& wo, int m, unsigned seed,
                         TransportMode mode = TransportMode::Radiance) {
    std::mt19937 rng(seed);
    double s = 0.0, s2 = 0.0;
    int valid = 0;
    for (int k = 0; k < m; ++k) {
        const float ul = uniform01(rng);
        const glm::vec2 u(uniform01(rng), uniform01(rng));
        const BsdfSample smp = bsdf.sample(wo, ul, u, mode);
        const double w = smp ? mean3(smp.weight) : 0.0;
        valid += smp ? 1 : 0;
        s += w;
        s2 += w * w;
    }
    MonteCarlo r;
    r.mean = s / m;
    r.sigma = std::sqrt(std::max(0.0, s2 / m - r.mean * r.mean) / m);
    r.validFraction = double(valid) / m;
    return r;
}

// A material of the given parameters (the rest at their defaults).
struct Params {
    float metallic = 0.f, roughness = 0.5f, specular = 0.f, ior = 1.5f, transmission = 0.f;
};
Material makeMaterial(const char* name, const glm::vec3& base, const Params& p) {
    Material m(name, base);
    m.metallic = p.metallic;
    m.roughness = p.roughness;
    m.specular = p.specular;
    m.ior = p.ior;
    m.transmission = p.transmission;
    return m;
}

Material metal(float roughness, const glm::vec3& base = glm::vec3(1.f)) {
    return makeMaterial("metal", base, Params{1.f, roughness});
}

Material plastic(float roughness, float specular, float ior, const glm::vec3& base) {
    return makeMaterial("plastic", base, Params{0.f, roughness, specular, ior});
}

Material glass(float ior, const glm::vec3& base = glm::vec3(1.f)) {
    return makeMaterial("glass", base, Params{0.f, 0.5f, 0.f, ior, 1.f});
}

// Error bound of the albedo table (ggxAlbedo) at (@p r, @p mu), for any F0 in [0, 1] (the
// albedo is F0 scale + bias, so the bound is the scale's plus the bias's): bilinear
// interpolation errs by at most (h^2 |f_xx| + h^2 |f_yy|) / 8, with h^2 f'' estimated by the
// table's second differences around the cell (doubled: they sample f'' only at the nodes), plus
// the nodes' own quadrature error, twice |I_64 - I_128| at the cell's corners.
double tableErrorBound(float r, float mu) {
    constexpr int N = kGgxAlbedoTableSize;
    const float step = 1.f / float(N - 1);
    const int i0 = std::min(int(r * (N - 1)), N - 2), j0 = std::min(int(mu * (N - 1)), N - 2);
    const auto node = [&](int i, int j) { return ggxAlbedo(float(i) * step, float(j) * step); };
    double dxx[2] = {0, 0}, dyy[2] = {0, 0}, nodes[2] = {0, 0};
    for (int i = i0; i <= i0 + 1; ++i) {
        for (int j = j0; j <= j0 + 1; ++j) {
            const int ic = std::clamp(i, 1, N - 2), jc = std::clamp(j, 1, N - 2);
            const GgxAlbedo fine = ggxAlbedoIntegral(float(i) * step, float(j) * step,
                                                     2 * kGgxAlbedoTableSamples);
            int k = 0;
            for (float GgxAlbedo::*f : {&GgxAlbedo::scale, &GgxAlbedo::bias}) {
                dxx[k] = std::max(dxx[k], std::abs(double(node(ic - 1, j).*f) -
                                                   2.0 * node(ic, j).*f + node(ic + 1, j).*f));
                dyy[k] = std::max(dyy[k], std::abs(double(node(i, jc - 1).*f) -
                                                   2.0 * node(i, jc).*f + node(i, jc + 1).*f));
                nodes[k] = std::max(nodes[k], 2.0 * std::abs(double(fine.*f) - node(i, j).*f));
                ++k;
            }
        }
    }
    double bound = 0.0;
    for (int k = 0; k < 2; ++k) bound += 2.0 * (dxx[k] + dyy[k]) / 8.0 + nodes[k];
    return bound;
}

// ---- GGX distribution -------------------------------------------------------------------------

TEST(MaterialGgx, DistributionIsNormalised) {
    // 2 pi * integral over theta of D(theta) cos theta sin theta = 1, by the midpoint rule in
    // theta (D is isotropic); the error estimate is the fine-coarse difference.
    for (float alpha : {0.02f, 0.1f, 0.3f, 0.6f, 1.0f}) {
        const auto integrate = [&](int n) {
            double s = 0.0;
            const double dt = 0.5 * kPiD / n;
            for (int i = 0; i < n; ++i) {
                const double t = (i + 0.5) * dt;
                const glm::vec3 h(float(std::sin(t)), 0.f, float(std::cos(t)));
                s += double(ggxD(alpha, h)) * std::cos(t) * std::sin(t) * dt;
            }
            return 2.0 * kPiD * s;
        };
        const double fine = integrate(200000), coarse = integrate(100000);
        // Float D: relative rounding of a few 1e-7 per value, averaged: 1e-6 of slack.
        const double tol = 2.0 * std::abs(fine - coarse) + 1e-6;
        EXPECT_NEAR(fine, 1.0, tol) << "alpha " << alpha;
    }
}

TEST(MaterialGgx, VisibleNormalsIntegrateToOne) {
    // The visible-normal density G1(wo) max(0, wo.h) D(h) / wo.z integrates to 1 over h (the
    // projected area of the visible microfacets equals the macro-surface's, Heitz 2014 eq. 18):
    // the normalisation of the Smith G1 the sampler relies on. Same quadrature as above in h.
    for (float alpha : {0.1f, 0.4f, 1.0f}) {
        for (double thetaO : {0.0, 45.0, 80.0}) {
            const glm::vec3 wo = dirFromAngles(thetaO, 20.0);
            // Midpoint rule in theta_h = (pi / 2) u1^2 (nodes crowd at the normal, where D
            // peaks), phi = 2 pi u2; dw = sin theta pi u1 du1 2 pi du2.
            const auto integrate = [&](int n) {
                double s = 0.0;
                for (int i = 0; i < n; ++i) {
                    const double u1 = (i + 0.5) / n;
                    const double th = 0.5 * kPiD * u1 * u1;
                    const double jac = std::sin(th) * kPiD * u1 * 2.0 * kPiD;
                    for (int j = 0; j < n; ++j) {
                        const double phi = 2.0 * kPiD * (j + 0.5) / n;
                        const glm::vec3 h(float(std::sin(th) * std::cos(phi)),
                                          float(std::sin(th) * std::sin(phi)), float(std::cos(th)));
                        s += double(ggxG1(alpha, wo)) * std::max(0.0, double(glm::dot(wo, h))) *
                             double(ggxD(alpha, h)) / double(wo.z) * jac;
                    }
                }
                return s / (double(n) * n);
            };
            const double fine = integrate(400), coarse = integrate(200);
            EXPECT_NEAR(fine, 1.0, 2.0 * std::abs(fine - coarse) + 1e-5)
                << "alpha " << alpha << " theta_o " << thetaO;
        }
    }
}

TEST(MaterialGgx, HeightCorrelatedMaskingShadowing) {
    // Heitz 2014: Lambda(theta) = (sqrt(1 + alpha^2 tan^2 theta) - 1) / 2 (eq. 72), the
    // height-correlated G2 = 1 / (1 + Lambda(wo) + Lambda(wi)) (eq. 99), which exceeds the
    // uncorrelated product G1(wo) G1(wi) away from the normal. Reference values in double.
    for (double alpha : {0.1, 0.5, 1.0}) {
        for (double to : {0.0, 40.0, 75.0}) {
            for (double ti : {10.0, 60.0, 85.0}) {
                const glm::vec3 wo = dirFromAngles(to, 0.0), wi = dirFromAngles(ti, 130.0);
                const auto lambda = [&](double deg) {
                    const double t = std::tan(deg * kPiD / 180.0);
                    return 0.5 * (std::sqrt(1.0 + alpha * alpha * t * t) - 1.0);
                };
                const double g2 = 1.0 / (1.0 + lambda(to) + lambda(ti));
                EXPECT_NEAR(ggxG2(float(alpha), wo, wi), g2, 1e-5 * g2);
                EXPECT_NEAR(ggxG1(float(alpha), wo), 1.0 / (1.0 + lambda(to)), 1e-5);
                if (to > 0.0) {
                    EXPECT_GT(ggxG2(float(alpha), wo, wi),
                              ggxG1(float(alpha), wo) * ggxG1(float(alpha), wi));
                }
            }
        }
    }
}

// ---- the GGX lobe: directional albedo, sampling consistency, white furnace --------------------

TEST(MaterialBsdf, GlossyAlbedoQuadratureMatchesSampleWeights) {
    // White metal: f = F D G2 / (4 cos_o cos_i) with F = 1 (Schlick of F0 = 1), times the
    // multiple-scattering scale 1 / E(mu_o) (F_ms = 1 for F = 1; bsdf.h). The directional albedo
    // by quadrature of eval() must equal the mean of sample()'s weights (which uses sample's
    // directions, its pdf and eval): a check that the three agree. Also: pdf() integrates to the
    // share of samples that return a direction (<= 1), and the white furnace: the albedo is
    // E_true / E_table = 1 within the table's error (tableErrorBound / E) and the quadrature's.
    // The single-scattering lobe alone loses energy: at roughness 1 and normal incidence its
    // albedo is exactly 1 - ln 2 (alpha = 1: D = 1/pi is uniform, h is cosine-distributed, wi
    // at 2 theta_h is above the horizon for theta_h < 45 deg, G2 = G1(wi) = 2x / (1 + x) with
    // x = cos 2 theta_h, so E = integral_0^1 x / (1 + x) dx = 1 - ln 2 = 0.3069; Kulla & Conty
    // 2017, fig. 2), checked on the integral the table is made of.
    {
        const double leastAlbedo = 1.0 - std::log(2.0);
        const double fine = ggxAlbedoIntegral(1.f, 1.f, 256)(1.f);
        const double coarse = ggxAlbedoIntegral(1.f, 1.f, 128)(1.f);
        EXPECT_NEAR(fine, leastAlbedo, 2.0 * std::abs(fine - coarse) + 1e-6)
            << "1 - ln 2 at normal incidence";
    }
    constexpr int kSamples = 100000;
    for (double thetaO : {0.0, 20.0, 60.0, 78.0}) {
        const glm::vec3 wo = dirFromAngles(thetaO, 30.0);
        for (float r : {0.3f, 0.5f, 0.8f, 1.0f}) {
            const Bsdf bsdf(metal(r));
            const Quadrature q = integrateWithError(wo, 128, [&](const glm::vec3& wi) {
                return mean3(bsdf.eval(wo, wi));
            });
            const MonteCarlo mc = sampleWeights(bsdf, wo, kSamples, 7u + unsigned(r * 10));
            const std::string what = "roughness " + std::to_string(r) + " theta_o " +
                                     std::to_string(thetaO);
            EXPECT_NEAR(q.value, mc.mean, q.error + 5.0 * mc.sigma) << what;
            // Energy: all of it, within the table's relative error.
            const double table = tableErrorBound(r, wo.z) / double(ggxAlbedo(r, wo.z)(1.f));
            EXPECT_NEAR(q.value, 1.0, q.error + table) << what;
            // The table (bsdf.glossyAlbedo) against the quadrature.
            EXPECT_NEAR(mean3(bsdf.glossyAlbedo(wo.z)), q.value, q.error + table) << what;
            // pdf integrates to the share of sample() calls that return a direction.
            const Quadrature p = integrateWithError(wo, 128, [&](const glm::vec3& wi) {
                return double(bsdf.pdf(wo, wi));
            });
            const double binomial = std::sqrt(mc.validFraction * (1 - mc.validFraction) / kSamples);
            EXPECT_NEAR(p.value, mc.validFraction, p.error + 5.0 * binomial + 1e-9) << what;
            EXPECT_LE(p.value, 1.0 + p.error) << what;
            std::printf("white metal r %.1f theta_o %2.0f: albedo %.5f (quadrature +-%.1e, "
                        "table +-%.1e, sampled %.5f +-%.1e), pdf integral %.5f\n",
                        double(r), thetaO, q.value, q.error, table, mc.mean, mc.sigma, p.value);
        }
    }
}

TEST(MaterialBsdf, MultipleScatteringAverage) {
    // E_avg = 2 integral E(mu) mu dmu from the table, against the same integral of the direct
    // quadrature (ggxAlbedoIntegral) by the midpoint rule on 64 nodes, within the table's error
    // at those nodes and the rule's (|Q_64 - Q_32|, doubled).
    for (float r : {0.2f, 0.5f, 0.8f, 1.f}) {
        const auto rule = [&](int n) {
            double sum = 0.0;
            for (int j = 0; j < n; ++j) {
                const float mu = (float(j) + 0.5f) / float(n);
                sum += double(ggxAlbedoIntegral(r, mu, kGgxAlbedoTableSamples)(1.f)) * mu;
            }
            return 2.0 * sum / double(n);
        };
        const double q64 = rule(64), q32 = rule(32);
        double table = 0.0;
        for (float mu : {0.05f, 0.3f, 0.6f, 0.95f}) table = std::max(table, tableErrorBound(r, mu));
        EXPECT_NEAR(ggxAlbedoAverage(r), q64, 2.0 * std::abs(q64 - q32) + table) << "r " << r;
    }
    // A smooth lobe scatters once: E_avg -> 1, no compensation.
    EXPECT_NEAR(ggxAlbedoAverage(0.f), 1.0, 1e-3);
}

TEST(MaterialBsdf, GgxAlbedoTable) {
    // The table's bilinear answer between nodes against the integral computed there directly
    // with four times the node's samples, within tableErrorBound (interpolation + nodes).
    for (float r : {0.17f, 0.42f, 0.66f, 0.93f}) {
        for (float mu : {0.05f, 0.13f, 0.37f, 0.61f, 0.88f}) {
            const GgxAlbedo direct = ggxAlbedoIntegral(r, mu, 4 * kGgxAlbedoTableSamples);
            const GgxAlbedo table = ggxAlbedo(r, mu);
            const double bound = tableErrorBound(r, mu);
            for (float f0 : {0.04f, 0.5f, 1.f})
                EXPECT_NEAR(table(f0), direct(f0), bound) << "r " << r << " mu " << mu;
        }
    }
}

TEST(MaterialBsdf, DiffusePlusSpecularKeepsEnergy) {
    // A white base under a dielectric specular layer: the diffuse gets 1 - E_spec(wo) of the
    // light, so the sum is 1 up to the table's error (tableErrorBound) and the quadrature's:
    // never above 1 beyond that, and not below either (E_spec includes the multiple-scattering
    // scale the lobe has). The quadrature nodes follow the GGX
    // lobe; the diffuse part is smooth on them.
    for (float ior : {1.5f, 3.0f}) {
        for (float r : {0.3f, 0.6f, 1.0f}) {
            const Bsdf bsdf(plastic(r, 1.f, ior, glm::vec3(1.f)));
            for (double thetaO : {10.0, 50.0, 80.0}) {
                const glm::vec3 wo = dirFromAngles(thetaO, -40.0);
                const Quadrature q = integrateWithError(wo, 128,
                    [&](const glm::vec3& wi) { return mean3(bsdf.eval(wo, wi)); });
                // The table's error, times the multiple-scattering scale (at most 1 / E).
                const double tol =
                    q.error + tableErrorBound(r, wo.z) / double(ggxAlbedo(r, wo.z)(1.f));
                EXPECT_LE(q.value, 1.0 + tol) << "ior " << ior << " r " << r << " " << thetaO;
                EXPECT_GE(q.value, 1.0 - tol) << "ior " << ior << " r " << r << " " << thetaO;
                // And sample() agrees with it (the mixture's one-sample MIS weights).
                const MonteCarlo mc = sampleWeights(bsdf, wo, 50000, 99u);
                EXPECT_NEAR(mc.mean, q.value, q.error + 5.0 * mc.sigma)
                    << "ior " << ior << " r " << r << " " << thetaO;
            }
        }
    }
}

TEST(MaterialBsdf, MixedMaterialPdfAndWeights) {
    // Every lobe but the glass at once: metal 0.4, specular, a coloured base. pdf() integrates
    // to the share of samples returning a direction; the sampled weights' mean equals the
    // quadrature of eval() (each channel's mean here).
    Material m = plastic(0.5f, 0.5f, 1.5f, glm::vec3(0.9f, 0.5f, 0.2f));
    m.metallic = 0.4f;
    const Bsdf bsdf(m);
    for (double thetaO : {5.0, 45.0, 75.0}) {
        const glm::vec3 wo = dirFromAngles(thetaO, 10.0);
        const Quadrature q = integrateWithError(wo, 128,
            [&](const glm::vec3& wi) { return mean3(bsdf.eval(wo, wi)); });
        const Quadrature p = integrateWithError(wo, 128,
            [&](const glm::vec3& wi) { return double(bsdf.pdf(wo, wi)); });
        const MonteCarlo mc = sampleWeights(bsdf, wo, 100000, 5u);
        EXPECT_NEAR(mc.mean, q.value, q.error + 5.0 * mc.sigma) << thetaO;
        const double binomial = std::sqrt(mc.validFraction * (1 - mc.validFraction) / 100000);
        EXPECT_NEAR(p.value, mc.validFraction, p.error + 5.0 * binomial + 1e-9) << thetaO;
        EXPECT_LE(q.value, 1.0 + q.error);
    }
}

// ---- chi-square: sample() against pdf() ---------------------------------------------------------

// Upper quantile of the chi-square distribution with @p dof degrees of freedom at significance
// @p alpha, by Wilson-Hilferty: dof (1 - 2/(9 dof) + z sqrt(2/(9 dof)))^3.
double chiSquareQuantile(int dof, double z) {
    const double k = dof;
    const double t = 1.0 - 2.0 / (9.0 * k) + z * std::sqrt(2.0 / (9.0 * k));
    return k * t * t * t;
}

void chiSquareTest(const Bsdf& bsdf, const glm::vec3& wo, const std::string& what) {
    // Bins uniform in cos theta (on wo's side) and phi: equal solid angle. Expected counts from
    // pdf() integrated over each bin (8 x 8 midpoints); the samples that return no direction
    // form one more bin whose expected share is what the pdf leaves. Bins expecting fewer than 5
    // are pooled (the chi-square approximation needs it).
    constexpr int kTheta = 16, kPhi = 32, kSub = 8, kSamples = 200000;
    std::vector<double> expected(kTheta * kPhi + 1, 0.0), observed(kTheta * kPhi + 1, 0.0);
    const double binArea = (1.0 / kTheta) * (2.0 * kPiD / kPhi);
    double total = 0.0;
    for (int a = 0; a < kTheta; ++a)
        for (int b = 0; b < kPhi; ++b) {
            double s = 0.0;
            for (int i = 0; i < kSub; ++i)
                for (int j = 0; j < kSub; ++j) {
                    const double z = (a + (i + 0.5) / kSub) / kTheta;
                    const double phi = 2.0 * kPiD * (b + (j + 0.5) / kSub) / kPhi;
                    const double sz = std::sqrt(std::max(0.0, 1.0 - z * z));
                    const glm::vec3 wi(float(sz * std::cos(phi)), float(sz * std::sin(phi)),
                                       float(z));
                    s += bsdf.pdf(wo, wi);
                }
            expected[a * kPhi + b] = s / (kSub * kSub) * binArea * kSamples;
            total += expected[a * kPhi + b];
        }
    expected[kTheta * kPhi] = std::max(0.0, kSamples - total);
    std::mt19937 rng(12345u);
    for (int k = 0; k < kSamples; ++k) {
        const float ul = uniform01(rng);
        const glm::vec2 u(uniform01(rng), uniform01(rng));
        const BsdfSample s = bsdf.sample(wo, ul, u);
        if (!s) {
            observed[kTheta * kPhi] += 1;
            continue;
        }
        ASSERT_GT(s.wi.z, 0.f) << what;
        const int a = std::min(int(s.wi.z * kTheta), kTheta - 1);
        double phi = std::atan2(double(s.wi.y), double(s.wi.x));
        if (phi < 0) phi += 2.0 * kPiD;
        const int b = std::min(int(phi / (2.0 * kPiD) * kPhi), kPhi - 1);
        observed[a * kPhi + b] += 1;
    }
    double chi2 = 0.0, pooledE = 0.0, pooledO = 0.0;
    int dof = -1;
    for (size_t i = 0; i < expected.size(); ++i) {
        if (expected[i] < 5.0) {
            pooledE += expected[i];
            pooledO += observed[i];
            continue;
        }
        chi2 += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
        ++dof;
    }
    if (pooledE >= 5.0) {
        chi2 += (pooledO - pooledE) * (pooledO - pooledE) / pooledE;
        ++dof;
    } else {
        EXPECT_LT(pooledO, 5.0 + 5.0 * std::sqrt(5.0)) << what << ": samples where pdf is ~0";
    }
    // z = 3.719: the 1e-4 upper tail of the standard normal.
    const double limit = chiSquareQuantile(dof, 3.719);
    EXPECT_LT(chi2, limit) << what << ": chi2 " << chi2 << " with " << dof << " dof";
}

TEST(MaterialBsdf, SamplingMatchesPdfChiSquare) {
    for (float r : {0.45f, 0.8f})
        for (double thetaO : {10.0, 50.0, 80.0})
            chiSquareTest(Bsdf(metal(r)), dirFromAngles(thetaO, 0.0),
                          "metal r " + std::to_string(r) + " theta_o " + std::to_string(thetaO));
    Material mixed = plastic(0.6f, 0.5f, 1.5f, glm::vec3(0.7f, 0.6f, 0.5f));
    mixed.metallic = 0.3f;
    chiSquareTest(Bsdf(mixed), dirFromAngles(40.0, 0.0), "mixed theta_o 40");
    chiSquareTest(Bsdf(Material("lambert", glm::vec3(0.5f))), dirFromAngles(30.0, 0.0),
                  "lambert");
}

// ---- reciprocity ------------------------------------------------------------------------------

TEST(MaterialBsdf, ReflectiveLobesAreReciprocal) {
    // The Lambert lobe: f(wo, wi) = f(wi, wo) (eval carries |cos theta_i|, divided out). Every
    // material is reciprocal with its adjoint: f_radiance(wo, wi) = f_importance(wi, wo) (its
    // diffuse layer's factor and its GGX lobes' multiple-scattering scale are taken towards the
    // eye, as Cycles does, so the GGX lobes alone are not reciprocal).
    Material mixed = plastic(0.4f, 0.5f, 1.5f, glm::vec3(0.8f, 0.4f, 0.3f));
    mixed.metallic = 0.5f;
    const std::vector<Material> lobes = {metal(0.3f, glm::vec3(0.9f, 0.6f, 0.3f)), metal(0.9f),
                                         Material("lambert", glm::vec3(0.3f, 0.5f, 0.7f))};
    std::mt19937 rng(3u);
    for (int k = 0; k < 2000; ++k) {
        const glm::vec3 wo = dirFromAngles(90.0 * uniform01(rng), 360.0 * uniform01(rng));
        const glm::vec3 wi = dirFromAngles(90.0 * uniform01(rng), 360.0 * uniform01(rng));
        if (wo.z < 1e-3f || wi.z < 1e-3f) continue;
        for (const Material& m : lobes) {
            const Bsdf b(m);
            const glm::vec3 a = b.eval(wo, wi, TransportMode::Radiance) / wi.z;
            const glm::vec3 c = b.eval(wi, wo, TransportMode::Importance) / wo.z;
            for (int ch = 0; ch < 3; ++ch)
                EXPECT_NEAR(a[ch], c[ch], 1e-5f * std::max(std::abs(a[ch]), 1e-30f)) << m.name;
            if (m.isLambert()) {
                const glm::vec3 d = b.eval(wi, wo) / wo.z;
                for (int ch = 0; ch < 3; ++ch) EXPECT_FLOAT_EQ(a[ch], d[ch]) << m.name;
            }
        }
        const Bsdf b(mixed);
        const glm::vec3 a = b.eval(wo, wi, TransportMode::Radiance) / wi.z;
        const glm::vec3 c = b.eval(wi, wo, TransportMode::Importance) / wo.z;
        for (int ch = 0; ch < 3; ++ch)
            EXPECT_NEAR(a[ch], c[ch], 1e-5f * std::max(std::abs(a[ch]), 1e-30f)) << "adjoint";
    }
}

TEST(MaterialBsdf, ReflectionIsTwoSided) {
    // Seen from below, a reflection lobe is the mirror image of itself seen from above.
    Material m = plastic(0.5f, 0.5f, 1.5f, glm::vec3(0.6f));
    m.metallic = 0.5f;
    const Bsdf b(m);
    const glm::vec3 wo = dirFromAngles(35.0, 10.0), wi = dirFromAngles(50.0, 200.0);
    const glm::vec3 flip(1.f, 1.f, -1.f);
    EXPECT_EQ(b.eval(wo, wi), b.eval(wo * flip, wi * flip));
    EXPECT_EQ(b.pdf(wo, wi), b.pdf(wo * flip, wi * flip));
    EXPECT_EQ(b.eval(wo, wi * flip), glm::vec3(0.f)) << "no transmission without glass";
}

// ---- smooth glass -------------------------------------------------------------------------------

// Fresnel reflectance of an interface from n1 to n2 at incidence angle @p thetaI (radians), in
// double, from Snell's law and the two polarisations (Born & Wolf): the reference of the tests.
double referenceFresnel(double n1, double n2, double thetaI) {
    const double st = n1 / n2 * std::sin(thetaI);
    if (st >= 1.0) return 1.0;
    const double ci = std::cos(thetaI), ct = std::sqrt(1.0 - st * st);
    const double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    const double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    return 0.5 * (rs * rs + rp * rp);
}

TEST(MaterialBsdf, SmoothGlassFresnelAndEnergy) {
    constexpr int kStrata = 20000;  // stratified lobe choice: shares exact to 1 / kStrata
    for (float ior : {1.33f, 1.5f, 2.4f}) {
        const Bsdf b(glass(ior));
        EXPECT_FALSE(b.roughEnoughForCache());
        EXPECT_NEAR(fresnelDielectric(1.f, ior), dielectricF0(ior), 1e-6f);
        EXPECT_NEAR(dielectricF0(1.5f), 0.04f, 1e-7f);
        for (double thetaDeg : {0.0, 30.0, 60.0, 85.0}) {
            for (int side : {1, -1}) {
                glm::vec3 wo = dirFromAngles(thetaDeg, 15.0);
                wo.z *= float(side);
                const double theta = thetaDeg * kPiD / 180.0;
                const double ref = side > 0 ? referenceFresnel(1.0, ior, theta)
                                            : referenceFresnel(ior, 1.0, theta);
                double reflected = 0.0, sumImportance = 0.0, sumRadiance = 0.0;
                for (int k = 0; k < kStrata; ++k) {
                    const float ul = (float(k) + 0.5f) / float(kStrata);
                    const BsdfSample s = b.sample(wo, ul, glm::vec2(0.5f));
                    ASSERT_TRUE(s);
                    ASSERT_EQ(s.lobe, BsdfLobe::Delta);
                    const BsdfSample si =
                        b.sample(wo, ul, glm::vec2(0.5f), TransportMode::Importance);
                    sumImportance += mean3(si.weight) / kStrata;
                    sumRadiance += mean3(s.weight) / kStrata;
                    if (!s.transmitted) {
                        reflected += 1.0 / kStrata;
                        EXPECT_NEAR(s.wi.z, wo.z, 1e-6f);
                        EXPECT_NEAR(s.wi.x, -wo.x, 1e-6f);
                    } else {
                        // Snell: n1 sin theta_i = n2 sin theta_t, on the other side, opposite phi.
                        const double n1 = side > 0 ? 1.0 : ior, n2 = side > 0 ? ior : 1.0;
                        const double sinT =
                            std::sqrt(double(s.wi.x) * s.wi.x + double(s.wi.y) * s.wi.y);
                        EXPECT_NEAR(n2 * sinT, n1 * std::sin(theta), 1e-5);
                        EXPECT_LT(s.wi.z * wo.z, 0.f);
                        EXPECT_LE(s.wi.x * wo.x, 0.f);
                    }
                }
                const std::string what = "ior " + std::to_string(ior) + " theta " +
                                         std::to_string(thetaDeg) + " side " + std::to_string(side);
                // Reflected share = exact Fresnel (float Fresnel: 1e-6; strata: 1 / kStrata).
                EXPECT_NEAR(reflected, ref, 1e-6 + 1.0 / kStrata) << what;
                // Reflection + transmission = 1 (white glass, importance: no eta^2).
                EXPECT_NEAR(sumImportance, 1.0, 1e-5) << what;
                // Radiance: the transmitted part is compressed by eta^2 = (n2 / n1)^2.
                const double eta = side > 0 ? ior : 1.0 / ior;
                EXPECT_NEAR(sumRadiance, ref + (1.0 - ref) / (eta * eta), 1e-5 + 1.0 / kStrata)
                    << what;
                // No non-delta part.
                EXPECT_EQ(b.eval(wo, dirFromAngles(20.0, 0.0)), glm::vec3(0.f));
                EXPECT_EQ(b.pdf(wo, dirFromAngles(20.0, 0.0)), 0.f);
            }
        }
        // Total internal reflection from inside beyond the critical angle asin(1/ior).
        const double critical = std::asin(1.0 / ior) * 180.0 / kPiD;
        glm::vec3 wo = dirFromAngles(critical + 5.0, 0.0);
        wo.z = -wo.z;
        for (float ul : {0.f, 0.5f, 0.99f})
            EXPECT_FALSE(b.sample(wo, ul, glm::vec2(0.5f)).transmitted) << "TIR, ior " << ior;
    }
}

TEST(MaterialBsdf, GlassTransmissionTint) {
    // The transmitted light is tinted by sqrt(base colour) (as Cycles: a tint met on the way in
    // and out), the reflection is not.
    const Bsdf b(glass(1.5f, glm::vec3(0.25f, 0.64f, 1.f)));
    const glm::vec3 wo = dirFromAngles(0.0, 0.0);
    const BsdfSample t = b.sample(wo, 0.9f, glm::vec2(0.5f), TransportMode::Importance);
    ASSERT_TRUE(t.transmitted);
    EXPECT_NEAR(t.weight.x / t.weight.z, 0.5f, 1e-6f);
    EXPECT_NEAR(t.weight.y / t.weight.z, 0.8f, 1e-6f);
    const BsdfSample r = b.sample(wo, 0.0f, glm::vec2(0.5f));
    ASSERT_FALSE(r.transmitted);
    EXPECT_EQ(r.weight.x, r.weight.z);
}

// ---- the shading frame -------------------------------------------------------------------------

TEST(MaterialBsdf, ShadingFrameIsOrthonormal) {
    // Right-handed and orthonormal to float rounding (1e-6) for normals all over the sphere,
    // including the poles, and toWorld inverts toLocal.
    std::mt19937 rng(11u);
    std::vector<glm::vec3> normals = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, -1, 0}};
    for (int k = 0; k < 500; ++k)
        normals.push_back(dirFromAngles(180.0 * uniform01(rng), 360.0 * uniform01(rng)));
    for (const glm::vec3& n : normals) {
        const ShadingFrame f = ShadingFrame::fromNormal(n);
        EXPECT_NEAR(glm::length(f.s), 1.f, 1e-6f);
        EXPECT_NEAR(glm::length(f.t), 1.f, 1e-6f);
        EXPECT_NEAR(glm::dot(f.s, f.t), 0.f, 1e-6f);
        EXPECT_NEAR(glm::dot(f.s, f.n), 0.f, 1e-6f);
        EXPECT_NEAR(glm::dot(f.t, f.n), 0.f, 1e-6f);
        EXPECT_NEAR(glm::dot(glm::cross(f.s, f.t), f.n), 1.f, 1e-6f);
        const glm::vec3 v(0.3f, -0.5f, 0.8f);
        const glm::vec3 back = f.toWorld(f.toLocal(v));
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(back[c], v[c], 1e-6f);
        EXPECT_NEAR(f.toLocal(n).z, 1.f, 1e-6f);
    }
}

// ---- Lambert: exactly today's material --------------------------------------------------------

TEST(MaterialBsdf, LambertIsExactlyTodaysMaterial) {
    const glm::vec3 albedo(0.73f, 0.41f, 0.12f);
    const Material m("wall", albedo);
    ASSERT_TRUE(m.isLambert());
    EXPECT_TRUE(Material().isLambert()) << "the defaults are Lambert";
    const Bsdf b(m);
    EXPECT_TRUE(b.isLambert());
    EXPECT_TRUE(b.roughEnoughForCache());
    EXPECT_EQ(b.diffuseAlbedo(), albedo) << "bit for bit";
    EXPECT_EQ(b.diffuseLayerFactor(0.3f), 1.f);
    EXPECT_EQ(b.glossyAlbedo(0.3f), glm::vec3(0.f));
    std::mt19937 rng(1u);
    for (int k = 0; k < 1000; ++k) {
        const glm::vec3 wo = dirFromAngles(89.0 * uniform01(rng), 360.0 * uniform01(rng));
        const glm::vec3 wi = dirFromAngles(89.0 * uniform01(rng), 360.0 * uniform01(rng));
        EXPECT_EQ(b.eval(wo, wi), albedo * kInvPiF * std::abs(wi.z));
        EXPECT_EQ(b.eval(wo, wi, TransportMode::Importance), albedo * kInvPiF * std::abs(wi.z));
        EXPECT_NEAR(b.pdf(wo, wi), wi.z * kInvPiF, 1e-7f);
        const float ul = uniform01(rng);
        const glm::vec2 u(uniform01(rng), uniform01(rng));
        const BsdfSample s = b.sample(wo, ul, u);
        ASSERT_TRUE(s);
        EXPECT_EQ(s.lobe, BsdfLobe::Diffuse);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(s.weight[ch], albedo[ch], 1e-6f);
    }
}

TEST(MaterialBsdf, RoughEnoughForCache) {
    EXPECT_TRUE(Bsdf(metal(kCacheRoughnessThreshold)).roughEnoughForCache());
    EXPECT_FALSE(Bsdf(metal(kCacheRoughnessThreshold - 0.01f)).roughEnoughForCache());
    EXPECT_FALSE(Bsdf(plastic(0.2f, 0.5f, 1.5f, glm::vec3(0.5f))).roughEnoughForCache());
    EXPECT_TRUE(Bsdf(plastic(0.9f, 0.5f, 1.5f, glm::vec3(0.5f))).roughEnoughForCache());
    // The stated property of the threshold: D 30 degrees off the normal >= 0.42 of its peak.
    const float a = ggxAlpha(kCacheRoughnessThreshold);
    EXPECT_GE(ggxD(a, dirFromAngles(30.0, 0.0)) / ggxD(a, glm::vec3(0.f, 0.f, 1.f)), 0.42f);
}

TEST(MaterialBsdf, DiffuseAlbedoOfLayers) {
    Material m = plastic(0.5f, 0.5f, 1.5f, glm::vec3(0.8f, 0.6f, 0.4f));
    m.metallic = 0.25f;
    m.transmission = 0.5f;
    const Bsdf b(m);
    // (1 - m)(1 - t) C
    const glm::vec3 expect = m.albedo * (0.75f * 0.5f);
    for (int ch = 0; ch < 3; ++ch) EXPECT_FLOAT_EQ(b.diffuseAlbedo()[ch], expect[ch]);
    EXPECT_LT(b.diffuseLayerFactor(1.f), 1.f);
    EXPECT_GT(b.diffuseLayerFactor(1.f), 0.9f) << "F0 0.04: the layer takes a few per cent";
}

// ---- material parameters: hash and range checks -----------------------------------------------

TEST(MaterialParams, LambertHashUnchangedByUnusedParameters) {
    Scene s;
    s.positions = {glm::vec3(0.f), glm::vec3(1.f, 0.f, 0.f), glm::vec3(0.f, 1.f, 0.f)};
    s.triangles = {{0u, 1u, 2u}};
    s.triangleMaterial = {0u};
    s.materials = {Material("m", glm::vec3(0.5f))};
    const uint64_t lambert = s.contentHash();
    s.materials[0].roughness = 0.1f;  // not used by a Lambert material
    s.materials[0].ior = 2.f;
    EXPECT_EQ(s.contentHash(), lambert);
    EXPECT_FALSE(s.materials[0] == Material("m", glm::vec3(0.5f))) << "operator== sees them";
    s.materials[0].specular = 0.5f;
    const uint64_t glossy = s.contentHash();
    EXPECT_NE(glossy, lambert);
    s.materials[0].roughness = 0.2f;
    EXPECT_NE(s.contentHash(), glossy);
}

std::string validationError(const Material& m) {
    try {
        validateMaterial("room.glb", m);
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

TEST(MaterialParams, OutOfRangeRefusedByMessage) {
    Material m("floor", glm::vec3(0.5f));
    EXPECT_EQ(validationError(m), "no error");
    m.metallic = 1.f;
    m.transmission = 1.f;
    m.roughness = 0.f;
    m.specular = 1.f;
    m.ior = 1.f;
    EXPECT_EQ(validationError(m), "no error") << "the ends of every range are allowed";
    const float nan = std::nanf("");
    const auto with = [](Material x, float Material::*field, float v) {
        x.*field = v;
        return x;
    };
    const Material base("floor", glm::vec3(0.5f));
    EXPECT_EQ(validationError(with(base, &Material::roughness, -0.1f)),
              "room.glb: material 'floor': roughness -0.1 is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::roughness, 1.5f)),
              "room.glb: material 'floor': roughness 1.5 is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::roughness, std::nextafter(1.f, 2.f))),
              "room.glb: material 'floor': roughness 1.0000001 is not in [0, 1]")
        << "a value just beyond the limit does not print as the limit";
    EXPECT_EQ(validationError(with(base, &Material::roughness, nan)),
              "room.glb: material 'floor': roughness nan is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::metallic, 1.01f)),
              "room.glb: material 'floor': metallic 1.01 is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::metallic, nan)),
              "room.glb: material 'floor': metallic nan is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::transmission, -1.f)),
              "room.glb: material 'floor': transmission -1 is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::specular, 2.f)),
              "room.glb: material 'floor': specular 2 is not in [0, 1]");
    EXPECT_EQ(validationError(with(base, &Material::ior, 0.5f)),
              "room.glb: material 'floor': ior 0.5 is not an index of refraction in [1, 1e6]");
    EXPECT_EQ(validationError(with(base, &Material::ior, INFINITY)),
              "room.glb: material 'floor': ior inf is not an index of refraction in [1, 1e6]");
    EXPECT_EQ(validationError(with(base, &Material::ior, nan)),
              "room.glb: material 'floor': ior nan is not an index of refraction in [1, 1e6]");
}

TEST(MaterialParams, SceneFromArraysRefusesThem) {
    // The Python module's Scene.from_arrays path (sceneFromArrays) runs the same check.
    const float v[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t t[] = {0, 1, 2};
    SceneArrays a;
    a.name = "<arrays>";
    a.vertices = v;
    a.vertexCount = 3;
    a.triangles = t;
    a.triangleCount = 1;
    Material m("glass", glm::vec3(1.f));
    m.ior = 0.9f;
    a.materials = {m};
    try {
        sceneFromArrays(a);
        ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "<arrays>: material 'glass': ior 0.9 is not an index of refraction in [1, 1e6]");
    }
}

}  // namespace
}  // namespace vdb_bake
