// Helpers shared by the tests: scratch directories, small files and scenes.
#pragma once

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake::test {

/// Area of the unit square [x0, x0 + 1] x [y0, y0 + 1] where a x + b y + c >= 0: the square
/// clipped by the half-plane (Sutherland-Hodgman, one plane), then the shoelace formula. Exact
/// coverage of a pixel by a straight edge, for the sampler and renderer tests.
inline double squareAreaInHalfPlane(double x0, double y0, double a, double b, double c) {
    using P = std::pair<double, double>;
    const std::vector<P> poly{{x0, y0}, {x0 + 1, y0}, {x0 + 1, y0 + 1}, {x0, y0 + 1}};
    std::vector<P> out;
    auto f = [&](const P& p) { return a * p.first + b * p.second + c; };
    for (size_t i = 0; i < poly.size(); ++i) {
        const P& p = poly[i];
        const P& q = poly[(i + 1) % poly.size()];
        const double fp = f(p), fq = f(q);
        if (fp >= 0) out.push_back(p);
        if ((fp >= 0) != (fq >= 0)) {
            const double t = fp / (fp - fq);
            out.push_back({p.first + t * (q.first - p.first), p.second + t * (q.second - p.second)});
        }
    }
    double area = 0;
    for (size_t i = 0; i < out.size(); ++i) {
        const P& p = out[i];
        const P& q = out[(i + 1) % out.size()];
        area += p.first * q.second - q.first * p.second;
    }
    return std::abs(area) / 2;
}

/// A fresh directory under the system temp dir, removed with the object.
class TempDir {
public:
    TempDir() {
        static int counter = 0;
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        std::string name = std::string("vdb_bake_test_") + std::to_string(::getpid()) + "_" +
                           std::to_string(counter++) + "_" + (info ? info->name() : "x");
        mPath = std::filesystem::temp_directory_path() / name;
        std::filesystem::remove_all(mPath);
        std::filesystem::create_directories(mPath);
    }
    ~TempDir() { std::filesystem::remove_all(mPath); }
    std::string path(const std::string& file) const { return (mPath / file).string(); }
    std::string write(const std::string& file, const std::string& contents) const {
        std::ofstream(path(file), std::ios::binary) << contents;
        return path(file);
    }

private:
    std::filesystem::path mPath;
};

inline bool fileExists(const std::string& p) { return std::filesystem::exists(p); }

/// A scene with one material (albedo 0.5) and the given triangles.
inline Scene makeScene(const std::vector<std::array<glm::vec3, 3>>& tris) {
    Scene s;
    s.materials.push_back(Material{"m", glm::vec3(0.5f), glm::vec3(0.f)});
    for (const auto& t : tris) {
        uint32_t base = uint32_t(s.positions.size());
        for (const auto& p : t) s.positions.push_back(p);
        s.triangles.push_back({base, base + 1, base + 2});
        s.triangleMaterial.push_back(0);
    }
    s.sourcePath = "test";
    return s;
}

/// Appends the quad a-b-c-d (two triangles a-b-c, a-c-d; front face counter-clockwise).
inline void addQuad(Scene& s, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, uint32_t mat) {
    const uint32_t base = uint32_t(s.positions.size());
    for (auto p : {a, b, c, d}) s.positions.push_back(p);
    s.triangles.push_back({base, base + 1, base + 2});
    s.triangles.push_back({base, base + 2, base + 3});
    s.triangleMaterial.push_back(mat);
    s.triangleMaterial.push_back(mat);
}

/// The source tree and the vdb_bake executable under test. Configured into tests/test_paths.cpp
/// only: an absolute path compiled into every test file would make each fresh clone (CI) miss
/// ccache for all of them.
const std::string& sourceDir();
const std::string& vdbBakeExe();

/// The bundled Cornell box scene file.
inline std::string cornellScenePath() { return sourceDir() + "/data/cornell/cornell.json"; }

}  // namespace vdb_bake::test
