// Lightmaps (export/lightmap.h) and the lightmap objects of a glTF import (Scene::
// triangleLightmapUV): a source answering E(p) from a formula stands in for a bake, so every
// texel's value is known; a glTF written here with shared meshes, nested nodes and a mesh
// without a second UV set checks that each triangle keeps the node (object) it came from through
// Assimp's PreTransformVertices.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>

#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include "formula_source.h"
#include "vdb_bake/export/gltf_export.h"
#include "vdb_bake/export/lightmap.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/export_job.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/image_codec.h"

namespace vdb_bake {
namespace {

using test::Field;
using test::FormulaSource;
using test::kBlack;
// A linear field, brighter towards +x and +y, a different weight per channel.
const Field kLinear = [](const glm::vec3& p) {
    return (1.f + p.x + 2.f * p.y) * glm::vec3(1.f, 2.f, 3.f);
};

// The unit square in z = 0 (two triangles, counter-clockwise from +z), its lightmap UVs the
// square shrunk into [0.1, 0.9]^2 (v up), one object "quad" of albedo (0.5, 0.25, 1).
Scene quadScene() {
    Scene s;
    s.sourcePath = "quad.glb";
    s.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    s.triangles = {{0, 1, 2}, {0, 2, 3}};
    s.materials = {Material("paint", glm::vec3(0.5f, 0.25f, 1.f))};
    s.triangleMaterial = {0, 0};
    auto uv = [&](uint32_t v) {
        return glm::vec2(0.1f + 0.8f * s.positions[v].x, 0.1f + 0.8f * s.positions[v].y);
    };
    for (const auto& t : s.triangles)
        s.triangleLightmapUV.push_back({uv(t[0]), uv(t[1]), uv(t[2])});
    s.triangleLightmapObject = {0, 0};
    s.lightmapObjects = {"quad"};
    return s;
}

// The world point of lightmap texel (x, y) of the quad scene's map of @p size texels.
glm::vec3 texelPoint(int x, int y, int size) {
    const float u = (float(x) + 0.5f) / float(size), v = 1.f - (float(y) + 0.5f) / float(size);
    return {(u - 0.1f) / 0.8f, (v - 0.1f) / 0.8f, 0.f};
}

TEST(Lightmap, EachChartTexelHoldsAlbedoTimesTheLightAtItsPoint) {
    const Scene scene = quadScene();
    const FormulaSource source(kLinear, kBlack);
    LightmapOptions options;
    options.size = 64;
    LightmapStats st;
    const std::vector<Lightmap> maps = bakeLightmaps(scene, source, 0.01f, options, &st);
    ASSERT_EQ(maps.size(), 1u);
    const Lightmap& m = maps[0];
    EXPECT_EQ(m.name, "quad");
    ASSERT_EQ(m.size, 64);
    size_t chart = 0, padding = 0;
    const glm::vec3 albedo(0.5f, 0.25f, 1.f);
    // The field over the quad spans [1, 4] x (1, 2, 3): padding reads points inside the quad.
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const size_t i = size_t(y) * 64 + size_t(x);
            const glm::vec3 got = m.shading[i];
            if (m.coverage[i] == 1) {
                ++chart;
                // The sample moves a hundredth of a voxel (1e-4) towards a centroid: the field
                // changes by at most 3e-4 of its value there, float rounding far less.
                const glm::vec3 want = albedo * kLinear(texelPoint(x, y, 64)) * kInvPiF;
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(got[c], want[c], 1e-3f * want[c]) << "texel " << x << ", " << y;
            } else if (m.coverage[i] == 2) {
                ++padding;
                for (int c = 0; c < 3; ++c) {
                    ASSERT_GE(got[c], albedo[c] * 1.f * float(c + 1) * kInvPiF * (1.f - 1e-4f));
                    ASSERT_LE(got[c], albedo[c] * 4.f * float(c + 1) * kInvPiF * (1.f + 1e-4f));
                }
            } else {
                ASSERT_EQ(got, glm::vec3(0.f)) << "texel " << x << ", " << y;
            }
        }
    // The chart is 0.8 x 64 = 51.2 texels wide: 51 or 52 texel centres per row and column.
    EXPECT_GE(chart, 51u * 51u);
    EXPECT_LE(chart, 52u * 52u);
    // Four texels of padding around a square chart: (w + 8)^2 - w^2 minus the corners' cut.
    EXPECT_GT(padding, 4u * 4u * 51u);
    EXPECT_LT(padding, (60u * 60u) - 51u * 51u);
    EXPECT_EQ(st.chartTexels, chart);
    EXPECT_EQ(st.paddingTexels, padding);
    EXPECT_EQ(st.overlappedTexels, 0u);
    EXPECT_EQ(st.objects, 1u);
    // The brightest chart texel's light: the field at the chart's far corner, blue channel.
    EXPECT_NEAR(m.brightestLight, 4.f * 3.f * kInvPiF, 0.05f * 3.f * kInvPiF);
}

TEST(Lightmap, AutomaticSizeGivesHalfAVoxelPerTexel) {
    const Scene scene = quadScene();
    const FormulaSource source(kLinear, kBlack);
    // 1 m^2 over 0.64 of the UV square: 1.25 m per UV unit, at 0.005 m per texel 250 texels,
    // rounded up to a multiple of 4.
    EXPECT_EQ(bakeLightmaps(scene, source, 0.01f, {})[0].size, 252);
    // A coarse voxel gives the smallest size, a fine one stops at the cap (and says so).
    EXPECT_EQ(bakeLightmaps(scene, source, 1.f, {})[0].size, LightmapOptions::kMinAutoSize);
    LightmapStats st;
    EXPECT_EQ(bakeLightmaps(scene, source, 1e-4f, {}, &st)[0].size, LightmapOptions::kMaxAutoSize);
    EXPECT_EQ(st.sizeCapped, 1u);
}

TEST(Lightmap, ReadsTheBackSideWhenTheFrontIsUnlit) {
    const Scene scene = quadScene();
    const FormulaSource source(kBlack, kLinear);
    LightmapOptions options;
    options.size = 32;
    const Lightmap m = bakeLightmaps(scene, source, 0.01f, options)[0];
    ASSERT_EQ(m.backSide, std::vector<uint8_t>({1, 1}));
    const size_t i = 16 * 32 + 16;
    ASSERT_EQ(m.coverage[i], 1);
    const glm::vec3 want = glm::vec3(0.5f, 0.25f, 1.f) * kLinear(texelPoint(16, 16, 32)) * kInvPiF;
    EXPECT_NEAR(m.shading[i].b, want.b, 1e-3f * want.b);
}

TEST(Lightmap, IndependentOfTheThreadCount) {
    const Scene scene = quadScene();
    const FormulaSource source(kLinear, kBlack);
    LightmapOptions options;
    options.size = 256;
    std::vector<Lightmap> one, two;
    tbb::task_arena(1).execute([&] { one = bakeLightmaps(scene, source, 0.01f, options); });
    tbb::task_arena(2).execute([&] { two = bakeLightmaps(scene, source, 0.01f, options); });
    ASSERT_EQ(one[0].shading.size(), two[0].shading.size());
    EXPECT_EQ(std::memcmp(one[0].shading.data(), two[0].shading.data(),
                          one[0].shading.size() * sizeof(glm::vec3)),
              0);
}

TEST(Lightmap, EmittersKeepVertexColours) {
    Scene scene = quadScene();
    scene.materials[0].emission = glm::vec3(1.f);
    EXPECT_FALSE(isLightmapped(scene, 0));
    const FormulaSource source(kLinear, kBlack);
    EXPECT_TRUE(bakeLightmaps(scene, source, 0.01f, {}).empty());
}

void expectRefused(const Scene& scene, const std::string& what) {
    const FormulaSource source(kLinear, kBlack);
    try {
        bakeLightmaps(scene, source, 0.01f, {});
        ADD_FAILURE() << "not refused: " << what;
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("quad.glb: object 'quad': "), std::string::npos) << m;
        EXPECT_NE(m.find(what), std::string::npos) << m;
        EXPECT_NE(m.find("no_lightmap"), std::string::npos) << m;
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
}

TEST(Lightmap, RefusesUVsThatCannotHoldALightmap) {
    {
        Scene s = quadScene();
        s.triangleLightmapUV[1][2] = glm::vec2(1.5f, 0.5f);
        expectRefused(s, "lies outside [0, 1] (u 1.5, v 0.5)");
    }
    {
        Scene s = quadScene();
        s.triangleLightmapUV[0][1].x = std::nanf("");
        expectRefused(s, "is not a finite number");
    }
    {
        // Both triangles on the same UVs: every chart texel inside two triangles.
        Scene s = quadScene();
        s.triangleLightmapUV[1] = s.triangleLightmapUV[0];
        expectRefused(s, "overlap:");
    }
    {
        Scene s = quadScene();
        for (auto& uv : s.triangleLightmapUV)
            uv = {glm::vec2(0.5f), glm::vec2(0.5f), glm::vec2(0.5f)};
        expectRefused(s, "cover no area");
    }
    // UVs just past the edge by float rounding are on it.
    Scene s = quadScene();
    for (size_t t = 0; t < 2; ++t)
        for (int k = 0; k < 3; ++k)
            s.triangleLightmapUV[t][size_t(k)] =
                glm::vec2(s.vertex(t, k)) * (1.f + 2e-4f) - glm::vec2(1e-4f);
    const FormulaSource source(kLinear, kBlack);
    EXPECT_NO_THROW(bakeLightmaps(s, source, 0.01f, {}));
    LightmapOptions bad;
    bad.size = 2;
    EXPECT_THROW(validate(bad), UsageError);
}

// The .glb of a lightmapped object: its own node and mesh, TEXCOORD_0 = the lightmap UVs, an
// unlit material whose base colour texture is the map at the file's light scale in sRGB.
TEST(Lightmap, GlbHoldsTheObjectWithItsLightmap) {
    const Scene scene = quadScene();
    const FormulaSource source(kLinear, kBlack);
    LightmapOptions options;
    options.size = 32;
    const std::vector<Lightmap> maps = bakeLightmaps(scene, source, 0.01f, options);
    const std::string path = ::testing::TempDir() + "lightmap_test.glb";
    GltfExportStats st;
    writeGlb(scene, LitMesh{}, maps, path, &st);
    EXPECT_EQ(st.lightmaps, 1u);
    EXPECT_EQ(st.lightmapTriangles, 2u);
    std::ifstream in(path, std::ios::binary);
    const std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, glb.data() + 12, 4);
    const nlohmann::json doc = nlohmann::json::parse(glb.substr(20, jsonLength));
    const std::string bin = glb.substr(20 + jsonLength + 8);
    ASSERT_EQ(doc["meshes"].size(), 1u);
    EXPECT_EQ(doc["meshes"][0]["name"], "quad");
    EXPECT_EQ(doc["nodes"][0]["name"], "quad");
    const auto& prim = doc["meshes"][0]["primitives"][0];
    EXPECT_FALSE(prim["attributes"].contains("COLOR_0"));
    EXPECT_FALSE(prim["attributes"].contains("TEXCOORD_1"));
    const auto& material = doc["materials"][int(prim["material"])];
    EXPECT_TRUE(material["extensions"].contains("KHR_materials_unlit"));
    EXPECT_FALSE(material["pbrMetallicRoughness"]["baseColorTexture"].contains("texCoord"));
    // TEXCOORD_0 is the lightmap UVs, v down.
    const auto& a = doc["accessors"][int(prim["attributes"]["TEXCOORD_0"])];
    const auto& v = doc["bufferViews"][int(a["bufferView"])];
    ASSERT_EQ(size_t(a["count"]), 4u);
    std::set<std::pair<int, int>> uvs;  // in hundredths
    for (size_t i = 0; i < 4; ++i) {
        float uv[2];
        std::memcpy(uv, bin.data() + size_t(v["byteOffset"]) + 8 * i, 8);
        uvs.insert({int(std::lround(uv[0] * 100)), int(std::lround(uv[1] * 100))});
        // Each vertex's v is 1 - its position's lightmap v.
        const float x = (uv[0] - 0.1f) / 0.8f, y = (1.f - uv[1] - 0.1f) / 0.8f;
        float p[3];
        std::memcpy(p,
                    bin.data() +
                        size_t(doc["bufferViews"][int(doc["accessors"][int(
                            prim["attributes"]["POSITION"])]["bufferView"])]["byteOffset"]) +
                        12 * i,
                    12);
        EXPECT_NEAR(p[0], x, 1e-5f);
        EXPECT_NEAR(p[1], y, 1e-5f);
    }
    EXPECT_EQ(uvs, (std::set<std::pair<int, int>>{{10, 10}, {10, 90}, {90, 10}, {90, 90}}));
    // The image: each texel the map's shading x the scale, 8-bit sRGB.
    const int texture = int(material["pbrMetallicRoughness"]["baseColorTexture"]["index"]);
    const auto& image = doc["images"][int(doc["textures"][texture]["source"])];
    EXPECT_EQ(image["mimeType"], "image/png");
    const auto& iv = doc["bufferViews"][int(image["bufferView"])];
    const std::string png = bin.substr(size_t(iv["byteOffset"]), size_t(iv["byteLength"]));
    std::string error;
    auto reader = imageCodec().open("lightmap.png", &png, error);
    ASSERT_TRUE(reader) << error;
    ASSERT_EQ(reader->info().width, 32);
    std::vector<unsigned char> px(32 * 32 * 3);
    ASSERT_TRUE(reader->read(3, PixelType::UInt8, px.data()));
    const float scale = doc["asset"]["extras"]["vdb_bake_light_scale"];
    EXPECT_NEAR(scale, 1.f / maps[0].brightestLight, 1e-6f * scale);
    int checked = 0;
    for (size_t i = 0; i < maps[0].shading.size(); ++i) {
        if (maps[0].coverage[i] != 1) continue;
        for (int c = 0; c < 3; ++c) {
            const float lin = std::min(1.f, maps[0].shading[i][c] * scale);
            const float s =
                lin <= 0.0031308f ? 12.92f * lin : 1.055f * std::pow(lin, 1 / 2.4f) - 0.055f;
            ASSERT_NEAR(float(px[3 * i + size_t(c)]), s * 255.f, 0.5f + 1e-3f);
        }
        ++checked;
    }
    EXPECT_GT(checked, 400);
}

// A glTF written by hand (external .bin): mesh "room" (floor and wall, two materials), mesh
// "tile" used by node TileA and by TileB (a child of Group), mesh "plain" without a second UV
// set.
struct Primitive {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec2> uv1;  // empty: no TEXCOORD_1
    int material = 0;
};

std::vector<glm::vec3> quadY(float x0, float z0, float size, float y) {
    // Facing +y, counter-clockwise from above.
    return {{x0, y, z0}, {x0, y, z0 + size}, {x0 + size, y, z0 + size}, {x0 + size, y, z0}};
}

// @p overlap: the room's wall on the floor's UVs. @p light: a point light above the floor.
std::string writeTestGltf(bool overlap = false, bool light = false) {
    const std::string dir =
        ::testing::TempDir() + "lightmap_gltf" + (overlap ? "_o" : "") + (light ? "_l" : "") + "/";
    std::filesystem::create_directories(dir);
    std::vector<std::vector<Primitive>> meshes = {
        {{quadY(0, 0, 2, 0), {{0.05f, 0.05f}, {0.05f, 0.95f}, {0.45f, 0.95f}, {0.45f, 0.05f}}, 0},
         {{{0, 0, 0}, {0, 2, 0}, {0, 2, 2}, {0, 0, 2}},
          overlap ? std::vector<glm::vec2>{{0.05f, 0.05f},
                                           {0.05f, 0.95f},
                                           {0.45f, 0.95f},
                                           {0.45f, 0.05f}}
                  : std::vector<glm::vec2>{{0.55f, 0.05f},
                                           {0.55f, 0.95f},
                                           {0.95f, 0.95f},
                                           {0.95f, 0.05f}},
          1}},
        {{quadY(0, 0, 0.25f, 0), {{0.1f, 0.1f}, {0.1f, 0.9f}, {0.9f, 0.9f}, {0.9f, 0.1f}}, 0}},
        {{quadY(0, 0, 0.5f, 3), {}, 0}}};
    std::string bin;
    nlohmann::json views = nlohmann::json::array(), accessors = nlohmann::json::array(),
                   jmeshes = nlohmann::json::array();
    auto add = [&](const void* data, size_t bytes, int count, const char* type, int component,
                   const nlohmann::json& extra) {
        views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
        bin.append(static_cast<const char*>(data), bytes);
        nlohmann::json acc = {{"bufferView", views.size() - 1},
                              {"componentType", component},
                              {"count", count},
                              {"type", type}};
        acc.update(extra);
        accessors.push_back(acc);
        return int(accessors.size()) - 1;
    };
    const char* names[] = {"room", "tile", "plain"};
    for (size_t m = 0; m < meshes.size(); ++m) {
        nlohmann::json prims = nlohmann::json::array();
        for (const Primitive& p : meshes[m]) {
            glm::vec3 lo(1e30f), hi(-1e30f);
            for (const glm::vec3& q : p.positions) {
                lo = glm::min(lo, q);
                hi = glm::max(hi, q);
            }
            nlohmann::json attrs;
            attrs["POSITION"] = add(p.positions.data(), 48, 4, "VEC3", 5126,
                                    {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}});
            std::vector<glm::vec2> uv0(4, glm::vec2(0.5f));
            attrs["TEXCOORD_0"] = add(uv0.data(), 32, 4, "VEC2", 5126, nlohmann::json::object());
            if (!p.uv1.empty())
                attrs["TEXCOORD_1"] =
                    add(p.uv1.data(), 32, 4, "VEC2", 5126, nlohmann::json::object());
            const uint32_t idx[6] = {0, 1, 2, 0, 2, 3};
            const int indices = add(idx, 24, 6, "SCALAR", 5125, nlohmann::json::object());
            prims.push_back(
                {{"attributes", attrs}, {"indices", indices}, {"material", p.material}});
        }
        jmeshes.push_back({{"name", names[m]}, {"primitives", prims}});
    }
    std::ofstream(dir + "scene.bin", std::ios::binary) << bin;
    nlohmann::json doc = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0, 1, 2, 4}}}}},
        {"nodes",
         {{{"name", "Room"}, {"mesh", 0}},
          {{"name", "TileA"}, {"mesh", 1}, {"translation", {0.5, 0.5, 0.5}}},
          {{"name", "Group"}, {"children", {3}}, {"translation", {1, 0, 0}}},
          {{"name", "TileB"}, {"mesh", 1}, {"translation", {0, 1, 1}}},
          {{"name", "Plain"}, {"mesh", 2}}}},
        {"meshes", jmeshes},
        {"materials",
         {{{"name", "white"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.8, 0.8, 1}}}}},
          {{"name", "red"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.2, 0.2, 1}}}}}}},
        {"accessors", accessors},
        {"bufferViews", views},
        {"buffers", {{{"uri", "scene.bin"}, {"byteLength", bin.size()}}}}};
    if (light) {
        doc["extensionsUsed"] = {"KHR_lights_punctual"};
        doc["extensions"] = {
            {"KHR_lights_punctual", {{"lights", {{{"type", "point"}, {"intensity", 200}}}}}}};
        doc["nodes"].push_back({{"name", "Lamp"},
                                {"translation", {1.0, 1.5, 1.0}},
                                {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
        doc["scenes"][0]["nodes"].push_back(5);
    }
    std::ofstream(dir + "scene.gltf") << doc.dump(1);
    return dir + "scene.gltf";
}

TEST(Lightmap, ImportKeepsEachNodeAsAnObject) {
    const Scene scene = loadScene(writeTestGltf());
    ASSERT_EQ(scene.triangleLightmapObject.size(), scene.triangles.size());
    ASSERT_EQ(scene.triangleLightmapUV.size(), scene.triangles.size());
    EXPECT_EQ(
        std::multiset<std::string>(scene.lightmapObjects.begin(), scene.lightmapObjects.end()),
        (std::multiset<std::string>{"Room", "TileA", "TileB"}));
    std::map<std::string, std::vector<size_t>> trisOf;
    size_t none = 0;
    for (size_t t = 0; t < scene.triangles.size(); ++t) {
        const uint32_t o = scene.triangleLightmapObject[t];
        if (o == Scene::kNoLightmap) {
            ++none;
            // Only the plain mesh, at y = 3, and it has no lightmap UVs.
            EXPECT_EQ(scene.vertex(t, 0).y, 3.f);
            EXPECT_TRUE(std::isnan(scene.triangleLightmapUV[t][0].x));
            continue;
        }
        trisOf[scene.lightmapObjects[o]].push_back(t);
    }
    EXPECT_EQ(none, 2u);
    ASSERT_EQ(trisOf["Room"].size(), 4u);
    ASSERT_EQ(trisOf["TileA"].size(), 2u);
    ASSERT_EQ(trisOf["TileB"].size(), 2u);
    // Each tile's triangles are that node's copy: TileA at y 0.5, TileB (Group + its own) at 1.
    for (size_t t : trisOf["TileA"])
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(scene.vertex(t, k).y, 0.5f);
            EXPECT_GE(scene.vertex(t, k).x, 0.5f);
            EXPECT_LE(scene.vertex(t, k).x, 0.75f);
        }
    for (size_t t : trisOf["TileB"])
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(scene.vertex(t, k).y, 1.f);
            EXPECT_GE(scene.vertex(t, k).x, 1.f);
            EXPECT_LE(scene.vertex(t, k).x, 1.25f);
        }
    // The lightmap UVs are the file's TEXCOORD_1 with v turned up: the tile's in [0.1, 0.9].
    for (size_t t : trisOf["TileB"])
        for (const glm::vec2& uv : scene.triangleLightmapUV[t]) {
            EXPECT_TRUE(std::abs(uv.x - 0.1f) < 1e-6f || std::abs(uv.x - 0.9f) < 1e-6f) << uv.x;
            EXPECT_TRUE(std::abs(uv.y - 0.1f) < 1e-6f || std::abs(uv.y - 0.9f) < 1e-6f) << uv.y;
        }
    // The room's wall (red) is in the right half of its UV square, the floor in the left.
    for (size_t t : trisOf["Room"])
        for (const glm::vec2& uv : scene.triangleLightmapUV[t])
            EXPECT_EQ(uv.x > 0.5f, scene.materials[scene.triangleMaterial[t]].name == "red");
    // And both tiles bake to their own lightmaps, no overlap.
    const FormulaSource source(kLinear, kLinear);
    LightmapStats st;
    const std::vector<Lightmap> maps = bakeLightmaps(scene, source, 0.01f, {}, &st);
    EXPECT_EQ(maps.size(), 3u);
    EXPECT_EQ(st.overlappedTexels, 0u);
}

// The export job end to end: a bake of the glTF, exported with lightmaps (three objects, the
// plain mesh on COLOR_0) and with lightmaps off (no lightmap); a scene whose charts overlap is
// refused by name with no file written.
TEST(Lightmap, ExportJobDrawsLightmapsOrRefusesOverlaps) {
    const std::string scene = writeTestGltf(false, true);
    const std::string dir = std::filesystem::path(scene).parent_path().string() + "/";
    BakeJobOptions bo;
    bo.voxelize.grid.resolution = 32;
    bo.voxelize.output = dir + "bake.vdb";
    bo.photons.photons = 20000;
    bakeJob(scene, bo);
    ExportJobOptions eo;
    eo.bake = dir + "bake.vdb";
    eo.scene = scene;
    eo.output = dir + "lit.glb";
    const ExportJobResult r = exportJob(eo);
    EXPECT_EQ(r.stats.lightmap.objects, 3u);
    EXPECT_EQ(r.stats.lightmap.triangles, 8u);
    EXPECT_EQ(r.stats.light.inputTriangles, 2u);  // the plain mesh
    EXPECT_EQ(r.stats.gltf.lightmaps, 3u);
    EXPECT_GT(r.stats.lightmap.chartTexels, 0u);
    eo.lightmaps = false;
    eo.output = dir + "colours.glb";
    const ExportJobResult c = exportJob(eo);
    EXPECT_EQ(c.stats.lightmap.objects, 0u);
    EXPECT_EQ(c.stats.light.inputTriangles, 10u);
    EXPECT_EQ(c.stats.gltf.lightmaps, 0u);

    // The same room with the wall drawn over the floor's UVs (same geometry: the bake fits).
    const std::string overlapping = writeTestGltf(true, true);
    eo.scene = overlapping;
    eo.lightmaps = true;
    eo.output = dir + "refused.glb";
    try {
        exportJob(eo);
        ADD_FAILURE() << "overlapping lightmap UVs not refused";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(overlapping + ": object 'Room': its lightmap UVs (TEXCOORD_1) overlap"),
                  std::string::npos)
            << m;
    }
    EXPECT_FALSE(std::filesystem::exists(eo.output));
}

}  // namespace
}  // namespace vdb_bake
