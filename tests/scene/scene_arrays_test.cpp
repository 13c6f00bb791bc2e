// sceneFromArrays (scene/scene_arrays.h): the scene a script hands over as arrays is the scene
// the same mesh loads as from a file (same content hash), and bad arrays are refused by a
// message naming the array and the row.
#include <gtest/gtest.h>

#include <vector>

#include "test_util.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/scene_arrays.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

// The Cornell box as arrays, from its loaded scene.
struct Arrays {
    std::vector<float> v;
    std::vector<uint32_t> t, m;
    SceneArrays a;
    explicit Arrays(const Scene& s) {
        for (const auto& p : s.positions) v.insert(v.end(), {p.x, p.y, p.z});
        for (const auto& tri : s.triangles) t.insert(t.end(), {tri[0], tri[1], tri[2]});
        m = s.triangleMaterial;
        a.vertices = v.data();
        a.vertexCount = s.positions.size();
        a.triangles = t.data();
        a.triangleCount = s.triangles.size();
        a.materialIndices = m.data();
        a.materials = s.materials;
        a.pointLights = s.pointLights;
        a.cameras = s.cameras;
        a.metersPerUnit = s.metersPerUnit;
    }
};

std::string errorOf(const SceneArrays& a) {
    try {
        sceneFromArrays(a);
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

TEST(SceneArrays, TheCornellBoxFromArraysIsTheLoadedScene) {
    const Scene file = loadScene(test::cornellScenePath());
    Arrays arrays(file);
    const Scene s = sceneFromArrays(arrays.a);
    EXPECT_EQ(s.contentHash(), file.contentHash());
    EXPECT_EQ(s.triangles, file.triangles);
    EXPECT_EQ(s.cameras.size(), file.cameras.size());
    EXPECT_EQ(s.sourcePath, "<arrays>");
}

TEST(SceneArrays, BadArraysAreRefusedByArrayAndRow) {
    const Scene file = loadScene(test::cornellScenePath());
    {
        Arrays x(file);
        x.t[3 * 5 + 1] = uint32_t(x.a.vertexCount);
        EXPECT_EQ(errorOf(x.a), "<arrays>: triangles: row 5 references vertex " +
                                    std::to_string(x.a.vertexCount) + " of " +
                                    std::to_string(x.a.vertexCount));
    }
    {
        Arrays x(file);
        x.v[3 * 7 + 2] = std::nanf("");
        EXPECT_EQ(errorOf(x.a), "<arrays>: vertices: row 7 has a non-finite coordinate");
    }
    {
        Arrays x(file);
        x.v[0] = 2e11f;
        EXPECT_EQ(errorOf(x.a), "<arrays>: vertices: row 0 has a coordinate beyond 1e11");
    }
    {
        Arrays x(file);
        x.m[2] = 99;
        EXPECT_EQ(errorOf(x.a), "<arrays>: material_indices: row 2 references material 99 of " +
                                    std::to_string(x.a.materials.size()));
    }
    {
        Arrays x(file);
        x.a.materials[0].albedo = glm::vec3(1.5f);
        EXPECT_EQ(errorOf(x.a), "<arrays>: material '" + x.a.materials[0].name +
                                    "' has albedo outside [0, 1]");
    }
    {
        Arrays x(file);
        x.a.materials.clear();
        EXPECT_EQ(errorOf(x.a), "<arrays>: materials: at least one material is needed");
    }
    {
        Arrays x(file);
        x.a.cameras[0].target = x.a.cameras[0].eye;
        EXPECT_EQ(errorOf(x.a), "<arrays>: camera '" + x.a.cameras[0].name +
                                    "': eye and target are the same point");
    }
    {
        Arrays x(file);
        x.a.pointLights.push_back({glm::vec3(278.f, 500.f, 279.f), glm::vec3(-1.f)});  // Cornell has none
        EXPECT_NE(errorOf(x.a).find("<arrays>: point light"), std::string::npos) << errorOf(x.a);
    }
}

TEST(SceneArrays, DegenerateTrianglesAreDroppedAndAllDegenerateIsRefused) {
    const float v[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0};
    const uint32_t t[] = {0, 1, 2, 0, 1, 3};  // the second is collinear
    SceneArrays a;
    a.vertices = v;
    a.vertexCount = 4;
    a.triangles = t;
    a.triangleCount = 2;
    a.materials.emplace_back("m");
    a.pointLights.push_back({glm::vec3(0, 0, 1), glm::vec3(1.f)});
    const Scene s = sceneFromArrays(a);
    EXPECT_EQ(s.triangleCount(), 1u);
    EXPECT_EQ(s.skippedDegenerate, 1u);
    a.triangles = t + 3;
    a.triangleCount = 1;
    EXPECT_EQ(errorOf(a), "<arrays>: scene has no triangles (all 1 triangles are degenerate)");
}

}  // namespace
}  // namespace vdb_bake
