#include "vdb_bake/materials/microfacet.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/geometric.hpp>

#include "vdb_bake/util/constants.h"

namespace vdb_bake {

namespace {

// Smallest cos theta_o the albedo integral uses: at exactly grazing incidence G1(wo) = 0 and the
// visible-normal weight G2 / G1 is 0 / 0 (its limit is finite; 1e-4 is within float noise of it).
constexpr float kGgxAlbedoMinCos = 1e-4f;

}  // namespace

float ggxAlpha(float roughness) {
    return std::max(roughness * roughness, kMinGgxAlpha);
}

float ggxD(float alpha, const glm::vec3& h) {
    const float c = h.z;
    if (!(c > 0.f)) return 0.f;
    const float a2 = alpha * alpha;
    // (a2 - 1) cos^2 + 1 written as a2 cos^2 + sin^2, sin^2 from the vector: no cancellation
    // near the normal, where the peak of a small alpha lies.
    const float d = a2 * c * c + (h.x * h.x + h.y * h.y);
    return a2 / (float(kPi) * d * d);
}

float ggxLambda(float alpha, const glm::vec3& w) {
    const float c2 = w.z * w.z;
    if (!(c2 > 0.f)) return INFINITY;
    const float tan2 = (w.x * w.x + w.y * w.y) / c2;
    return 0.5f * (std::sqrt(1.f + alpha * alpha * tan2) - 1.f);
}

float ggxG1(float alpha, const glm::vec3& w) {
    return 1.f / (1.f + ggxLambda(alpha, w));
}

float ggxG2(float alpha, const glm::vec3& wo, const glm::vec3& wi) {
    return 1.f / (1.f + ggxLambda(alpha, wo) + ggxLambda(alpha, wi));
}

glm::vec3 sampleGgxVisibleNormal(float alpha, const glm::vec3& wo, const glm::vec2& u) {
    // Stretch wo into the configuration where the distribution is the unit hemisphere (sec. 3.2).
    const glm::vec3 vh = glm::normalize(glm::vec3(alpha * wo.x, alpha * wo.y, wo.z));
    const float lensq = vh.x * vh.x + vh.y * vh.y;
    const glm::vec3 t1 =
        lensq > 1e-12f ? glm::vec3(-vh.y, vh.x, 0.f) / std::sqrt(lensq) : glm::vec3(1.f, 0.f, 0.f);
    const glm::vec3 t2 = glm::cross(vh, t1);
    // A point on the projected area of the visible hemisphere (sec. 4.2).
    const float r = std::sqrt(u.x);
    const float phi = float(2.0 * kPi) * u.y;
    const float p1 = r * std::cos(phi);
    float p2 = r * std::sin(phi);
    const float s = 0.5f * (1.f + vh.z);
    p2 = (1.f - s) * std::sqrt(std::max(0.f, 1.f - p1 * p1)) + s * p2;
    // Reprojected onto the hemisphere (sec. 4.3) and unstretched (sec. 3.4).
    const glm::vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.f, 1.f - p1 * p1 - p2 * p2)) * vh;
    return glm::normalize(glm::vec3(alpha * nh.x, alpha * nh.y, std::max(0.f, nh.z)));
}

float ggxReflectionPdf(float alpha, const glm::vec3& wo, const glm::vec3& wi) {
    if (!(wo.z > 0.f) || !(wi.z > 0.f)) return 0.f;
    const glm::vec3 h = glm::normalize(wo + wi);
    return ggxG1(alpha, wo) * ggxD(alpha, h) / (4.f * wo.z);
}

glm::vec3 fresnelSchlick(const glm::vec3& f0, float cosTheta) {
    const float m = std::clamp(1.f - cosTheta, 0.f, 1.f);
    const float m2 = m * m;
    return f0 + (glm::vec3(1.f) - f0) * (m2 * m2 * m);
}

float dielectricF0(float ior) {
    const float r = (ior - 1.f) / (ior + 1.f);
    return r * r;
}

float fresnelDielectric(float cosThetaI, float eta) {
    cosThetaI = std::clamp(cosThetaI, -1.f, 1.f);
    if (cosThetaI < 0.f) {  // from inside: the interface seen the other way round
        eta = 1.f / eta;
        cosThetaI = -cosThetaI;
    }
    const float sin2T = (1.f - cosThetaI * cosThetaI) / (eta * eta);
    if (sin2T >= 1.f) return 1.f;
    const float cosT = std::sqrt(std::max(0.f, 1.f - sin2T));
    const float rPar = (eta * cosThetaI - cosT) / (eta * cosThetaI + cosT);
    const float rPerp = (cosThetaI - eta * cosT) / (cosThetaI + eta * cosT);
    return 0.5f * (rPar * rPar + rPerp * rPerp);
}

GgxAlbedo ggxAlbedoIntegral(float roughness, float cosThetaO, int samples) {
    const float alpha = ggxAlpha(roughness);
    const float mu = std::clamp(cosThetaO, kGgxAlbedoMinCos, 1.f);
    const glm::vec3 wo(std::sqrt(1.f - mu * mu), 0.f, mu);
    // With h drawn from the visible normals, f cos / pdf = F G2 / G1(wo): a smooth integrand,
    // so a stratified grid converges fast at every roughness. Sums in double.
    double e1 = 0.0, es = 0.0;
    const float g1o = ggxG1(alpha, wo);
    for (int i = 0; i < samples; ++i) {
        for (int j = 0; j < samples; ++j) {
            const glm::vec2 u((float(i) + 0.5f) / float(samples),
                              (float(j) + 0.5f) / float(samples));
            const glm::vec3 h = sampleGgxVisibleNormal(alpha, wo, u);
            const float woh = glm::dot(wo, h);
            const glm::vec3 wi = 2.f * woh * h - wo;
            if (!(wi.z > 0.f) || !(woh > 0.f)) continue;
            const double w = double(ggxG2(alpha, wo, wi)) / double(g1o);
            const double m = 1.0 - double(woh);
            e1 += w;
            es += w * m * m * m * m * m;
        }
    }
    const double n = double(samples) * double(samples);
    return GgxAlbedo{float((e1 - es) / n), float(es / n)};
}

GgxAlbedo ggxAlbedo(float roughness, float cosThetaO) {
    constexpr int N = kGgxAlbedoTableSize;
    // Function-local static: computed once, thread-safe (C++11 magic statics).
    static const std::vector<GgxAlbedo> table = [] {
        std::vector<GgxAlbedo> t(size_t(N) * N);
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j)
                t[size_t(i) * N + j] = ggxAlbedoIntegral(
                    float(i) / float(N - 1), float(j) / float(N - 1), kGgxAlbedoTableSamples);
        return t;
    }();
    const float x = std::clamp(roughness, 0.f, 1.f) * float(N - 1);
    const float y = std::clamp(cosThetaO, 0.f, 1.f) * float(N - 1);
    const int i0 = std::min(int(x), N - 2), j0 = std::min(int(y), N - 2);
    const float fx = x - float(i0), fy = y - float(j0);
    const auto at = [&](int i, int j) { return table[size_t(i) * N + j]; };
    const auto lerp2 = [&](float GgxAlbedo::*field) {
        const float a = at(i0, j0).*field * (1.f - fy) + at(i0, j0 + 1).*field * fy;
        const float b = at(i0 + 1, j0).*field * (1.f - fy) + at(i0 + 1, j0 + 1).*field * fy;
        return a * (1.f - fx) + b * fx;
    };
    return GgxAlbedo{lerp2(&GgxAlbedo::scale), lerp2(&GgxAlbedo::bias)};
}

float ggxAlbedoAverage(float roughness) {
    constexpr int N = kGgxAlbedoTableSize, kMu = 256;
    static const std::vector<float> table = [] {
        std::vector<float> t(static_cast<size_t>(N));
        for (int i = 0; i < N; ++i) {
            double sum = 0.0;
            for (int j = 0; j < kMu; ++j) {
                const float mu = (float(j) + 0.5f) / float(kMu);
                sum += double(ggxAlbedo(float(i) / float(N - 1), mu)(1.f)) * double(mu);
            }
            t[size_t(i)] = float(2.0 * sum / double(kMu));
        }
        return t;
    }();
    const float x = std::clamp(roughness, 0.f, 1.f) * float(N - 1);
    const int i0 = std::min(int(x), N - 2);
    const float f = x - float(i0);
    return table[size_t(i0)] * (1.f - f) + table[size_t(i0) + 1] * f;
}

}  // namespace vdb_bake
