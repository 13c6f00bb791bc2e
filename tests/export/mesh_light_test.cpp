// The light on a mesh (export/mesh_light.h) against light fields known in closed form: a source
// answering E(p) from a formula stands in for a bake, so every corner's value, the refinement's
// error and the mesh's shape can be checked exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <set>

#include <tbb/task_arena.h>

#include "formula_source.h"
#include "vdb_bake/export/mesh_light.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

using test::Field;
using test::FormulaSource;
using test::kBlack;

// The unit square [0,1]^2 in z = 0 as an n x n grid of quads, two triangles each, CCW from +z.
void square(int n, std::vector<glm::vec3>& v, std::vector<std::array<uint32_t, 3>>& t) {
    v.clear();
    t.clear();
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) v.emplace_back(float(i) / n, float(j) / n, 0.f);
    auto id = [n](int i, int j) { return uint32_t(j * (n + 1) + i); };
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
}

double area(const LitMesh& m) {
    double a = 0.0;
    for (const auto& tr : m.triangles) {
        const glm::dvec3 p0(m.positions[tr[0]]), p1(m.positions[tr[1]]), p2(m.positions[tr[2]]);
        a += 0.5 * glm::cross(p1 - p0, p2 - p0).z;  // signed: CCW from +z is positive
    }
    return a;
}

// The light the mesh's vertex colours show at @p p (linear interpolation in the triangle that
// holds it), or -1 when no triangle does.
float interpolated(const LitMesh& m, const glm::vec2& p, int channel) {
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const glm::vec3 a = m.positions[m.triangles[t][0]], b = m.positions[m.triangles[t][1]],
                        c = m.positions[m.triangles[t][2]];
        const float d = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
        const float u = ((b.x - p.x) * (c.y - p.y) - (c.x - p.x) * (b.y - p.y)) / d;
        const float v = ((c.x - p.x) * (a.y - p.y) - (a.x - p.x) * (c.y - p.y)) / d;
        const float w = 1.f - u - v;
        if (u >= 0.f && v >= 0.f && w >= 0.f)
            return u * m.light[3 * t][channel] + v * m.light[3 * t + 1][channel] +
                   w * m.light[3 * t + 2][channel];
    }
    return -1.f;
}

// A spot of light: a Gaussian of width 0.1 around (0.3, 0.6) on a dim base.
const Field kSpot = [](const glm::vec3& p) {
    const float r2 = (p.x - 0.3f) * (p.x - 0.3f) + (p.y - 0.6f) * (p.y - 0.6f);
    const float e = 1.f + 20.f * std::exp(-r2 / (2 * 0.01f));
    return glm::vec3(e, 0.5f * e, 2.f);
};

TEST(MeshLight, LinearFieldNeedsNoRefinementAndCornersAreEOverPi) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(2, v, t);
    const Field linear = [](const glm::vec3& p) {
        return glm::vec3(1.f + 3.f * p.x, 2.f + p.y, 5.f);
    };
    FormulaSource src(linear, kBlack);
    MeshLightStats st;
    const LitMesh m = lightMesh(v, t, src, MeshLightOptions{}, &st);
    EXPECT_EQ(st.rounds, 0);
    ASSERT_EQ(m.triangleCount(), t.size());
    for (size_t i = 0; i < t.size(); ++i)
        for (int k = 0; k < 3; ++k) {
            const glm::vec3 want = linear(v[t[i][k]]) * kInvPiF;
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(m.light[3 * i + k][c], want[c], 1e-6f * want[c]) << i << " " << k;
        }
    EXPECT_LT(st.worstError, 1e-5);
}

TEST(MeshLight, RefinesASpotToTheToleranceWithoutCracks) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(1, v, t);
    FormulaSource src(kSpot, kBlack);
    MeshLightOptions o;
    o.tolerance = 0.05f;
    MeshLightStats st;
    const LitMesh m = lightMesh(v, t, src, o, &st);
    EXPECT_GT(st.rounds, 3);
    EXPECT_FALSE(st.capped);
    // Every tested point (each triangle's edge midpoints and centre) meets the tolerance.
    EXPECT_LE(st.worstError, 0.05);
    // The square is covered once: the signed areas add up to 1 and every edge inside it is
    // shared by exactly two triangles (no T-junction: the edge split on one side is split on
    // the other), every edge on its border by one.
    EXPECT_NEAR(area(m), 1.0, 1e-5);
    std::map<std::pair<uint32_t, uint32_t>, int> uses;
    for (const auto& tr : m.triangles)
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = tr[k], b = tr[(k + 1) % 3];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    for (const auto& [edge, n] : uses) {
        const glm::vec3 a = m.positions[edge.first], b = m.positions[edge.second];
        const bool border = (a.x == b.x && (a.x == 0.f || a.x == 1.f)) ||
                            (a.y == b.y && (a.y == 0.f || a.y == 1.f));
        EXPECT_EQ(n, border ? 1 : 2) << a.x << "," << a.y << " - " << b.x << "," << b.y;
    }
    // The corners' barycentric coordinates rebuild their positions in the parent.
    for (size_t i = 0; i < m.triangleCount(); ++i)
        for (int k = 0; k < 3; ++k) {
            const glm::vec3& w = m.barycentric[3 * i + k];
            const auto& pt = t[m.parent[i]];
            const glm::vec3 p = w.x * v[pt[0]] + w.y * v[pt[1]] + w.z * v[pt[2]];
            EXPECT_NEAR(glm::length(p - m.positions[m.triangles[i][k]]), 0.f, 1e-6f);
            EXPECT_NEAR(w.x + w.y + w.z, 1.f, 1e-6f);
        }
    // Between the tested points the colours follow the light too: RMS error over random points
    // at most a third of the unrefined mesh's (a smooth field's interpolation error falls with
    // the square of the edge; here the edges shrink 8x or more near the spot).
    MeshLightOptions flat;
    flat.refine = false;
    const LitMesh coarse = lightMesh(v, t, src, flat);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.001f, 0.999f);
    double fine2 = 0.0, coarse2 = 0.0;
    for (int i = 0; i < 2000; ++i) {
        const glm::vec2 p(u(rng), u(rng));
        const float want = kSpot(glm::vec3(p, 0.f)).r * kInvPiF;
        fine2 += std::pow(interpolated(m, p, 0) - want, 2.0);
        coarse2 += std::pow(interpolated(coarse, p, 0) - want, 2.0);
    }
    EXPECT_LT(std::sqrt(fine2), std::sqrt(coarse2) / 3.0);
}

TEST(MeshLight, CapAndMinimumEdgeStopTheRefinement) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(1, v, t);
    FormulaSource src(kSpot, kBlack);
    MeshLightOptions o;
    o.maxTriangles = 50;
    MeshLightStats st;
    const LitMesh m = lightMesh(v, t, src, o, &st);
    EXPECT_LE(m.triangleCount(), 50u);
    EXPECT_TRUE(st.capped);
    EXPECT_NEAR(area(m), 1.0, 1e-5);
    // Edges of at most twice min_edge are not split: with min_edge 0.8 the square's sides (1)
    // stay whole and only its diagonal (1.41) may be split once.
    MeshLightOptions coarse;
    coarse.minEdge = 0.8f;
    const LitMesh c = lightMesh(v, t, src, coarse, &st);
    EXPECT_LE(c.triangleCount(), 4u);
    EXPECT_FALSE(st.capped);
}

TEST(MeshLight, BackSideOnlyWhenTheFrontIsUnlit) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(1, v, t);
    const Field two = [](const glm::vec3&) { return glm::vec3(2.f); };
    const Field three = [](const glm::vec3&) { return glm::vec3(3.f); };
    {
        FormulaSource src(kBlack, three);  // only the back receives light
        MeshLightStats st;
        const LitMesh m = lightMesh(v, t, src, MeshLightOptions{}, &st);
        EXPECT_EQ(st.backSideTriangles, 2u);
        for (uint8_t b : m.backSide) EXPECT_EQ(b, 1);
        for (const glm::vec3& l : m.light) EXPECT_FLOAT_EQ(l.g, 3.f * kInvPiF);
    }
    {
        FormulaSource src(two, three);  // both lit: the front
        const LitMesh m = lightMesh(v, t, src, MeshLightOptions{});
        for (uint8_t b : m.backSide) EXPECT_EQ(b, 0);
        for (const glm::vec3& l : m.light) EXPECT_FLOAT_EQ(l.g, 2.f * kInvPiF);
    }
}

TEST(MeshLight, UnsharedVerticesOfOneEdgeSplitTogether) {
    // Two triangles of the unit square with their own copies of the diagonal's ends (as an
    // importer may leave them): the diagonal must split once, for both.
    const std::vector<glm::vec3> v = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0},
                                      {0, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    const std::vector<std::array<uint32_t, 3>> t = {{0, 1, 2}, {3, 4, 5}};
    FormulaSource src(kSpot, kBlack);
    const LitMesh m = lightMesh(v, t, src, MeshLightOptions{});
    ASSERT_GT(m.triangleCount(), 8u);
    // By position: every inner edge used twice.
    std::map<std::array<float, 4>, int> uses;
    for (const auto& tr : m.triangles)
        for (int k = 0; k < 3; ++k) {
            glm::vec3 a = m.positions[tr[k]], b = m.positions[tr[(k + 1) % 3]];
            if (std::tie(a.x, a.y) > std::tie(b.x, b.y)) std::swap(a, b);
            ++uses[{a.x, a.y, b.x, b.y}];
        }
    for (const auto& [e, n] : uses) {
        const bool border = (e[0] == e[2] && (e[0] == 0.f || e[0] == 1.f)) ||
                            (e[1] == e[3] && (e[1] == 0.f || e[1] == 1.f));
        EXPECT_EQ(n, border ? 1 : 2) << e[0] << "," << e[1] << " - " << e[2] << "," << e[3];
    }
}

TEST(MeshLight, SameResultAtAnyThreadCount) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(3, v, t);
    FormulaSource src(kSpot, kBlack);
    auto run = [&](int threads) {
        tbb::task_arena arena(threads);
        LitMesh m;
        arena.execute([&] { m = lightMesh(v, t, src, MeshLightOptions{}); });
        return m;
    };
    const LitMesh a = run(1), b = run(2);
    ASSERT_EQ(a.triangles, b.triangles);
    ASSERT_EQ(a.positions.size(), b.positions.size());
    for (size_t i = 0; i < a.light.size(); ++i) ASSERT_EQ(a.light[i], b.light[i]) << i;
}

TEST(MeshLight, RefusesBadOptionsAndMeshesByName) {
    std::vector<glm::vec3> v;
    std::vector<std::array<uint32_t, 3>> t;
    square(1, v, t);
    FormulaSource src(kSpot, kBlack);
    auto message = [&](const MeshLightOptions& o, const std::vector<glm::vec3>& vv,
                       const std::vector<std::array<uint32_t, 3>>& tt) {
        try {
            lightMesh(vv, tt, src, o);
        } catch (const UsageError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    MeshLightOptions o;
    o.tolerance = 0.f;
    EXPECT_NE(message(o, v, t).find("tolerance 0: must be a finite number > 0"), std::string::npos)
        << message(o, v, t);
    o.tolerance = std::nanf("");
    EXPECT_NE(message(o, v, t).find("tolerance nan"), std::string::npos) << message(o, v, t);
    o = {};
    o.maxTriangles = 0;
    EXPECT_NE(message(o, v, t).find("max_triangles 0: must be in [1, 2147483648]"),
              std::string::npos)
        << message(o, v, t);
    auto badIndex = t;
    badIndex[1][2] = 9;
    EXPECT_NE(message({}, v, badIndex).find("triangles[1]: vertex 9 out of range (4 positions)"),
              std::string::npos);
    auto badPoint = v;
    badPoint[2].y = std::numeric_limits<float>::infinity();
    EXPECT_NE(message({}, badPoint, t).find("positions[2]: not finite"), std::string::npos);
}

}  // namespace
}  // namespace vdb_bake
