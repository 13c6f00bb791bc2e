// Helpers shared by the tests: scratch directories, small files and scenes.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "vdb_bake/scene/scene.h"

namespace vdb_bake::test {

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
