// The USD writer (export/usd_export.h) on the Cornell box and on small scenes built here: the
// stage's structure as text (the usd-core and Blender tests, tests/export/*.py, read it with
// real USD clients), name sanitizing, string and asset-path escaping, relative asset paths, and
// its refusals by message, with no file left behind.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "test_util.h"
#include "vdb_bake/export/usd_export.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/voxelize_job.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::string readText(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

size_t count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}

// The elements of array attribute @p decl ("point3f[] points") in @p usda: top-level commas + 1.
size_t arrayLength(const std::string& usda, const std::string& decl) {
    const size_t at = usda.find(decl + " = [");
    if (at == std::string::npos) return 0;
    const size_t begin = at + decl.size() + 4, end = usda.find(']', begin);
    if (end == begin) return 0;
    size_t n = 1;
    int depth = 0;
    for (size_t i = begin; i < end; ++i) {
        if (usda[i] == '(') ++depth;
        if (usda[i] == ')') --depth;
        if (usda[i] == ',' && depth == 0) ++n;
    }
    return n;
}

// A voxelized Cornell box (display grids, emission 0: enough for the volume's fields).
std::string voxelizeCornell(const TempDir& dir, const std::string& name, GridStyle style) {
    VoxelizeJobOptions opt;
    opt.grid.resolution = 16;
    opt.file.gridStyle = style;
    opt.output = dir.path(name);
    voxelizeJob(test::cornellScenePath(), opt);
    return opt.output;
}

TEST(UsdExport, CornellStageHoldsTheMeshMaterialsAndVolume) {
    TempDir dir;
    const std::string vdb = voxelizeCornell(dir, "cornell.vdb", GridStyle::Blender);
    const Scene scene = loadSceneJob(test::cornellScenePath());
    fs::create_directories(dir.path("stage"));
    const std::string usda = dir.path("stage/cornell.usda");
    const UsdVolumeSource volume = usdVolumeOfBake(vdb);
    ASSERT_EQ(volume.fields.size(), 3u);
    UsdExportOptions opt;
    opt.metersPerUnit = scene.metersPerUnit;
    const UsdExportStats stats =
        writeUsdStage(usda, usdMeshOfScene(scene), scene.materials, volume, opt);
    const std::string text = readText(usda);
    EXPECT_EQ(stats.bytes, text.size());
    EXPECT_EQ(text.rfind("#usda 1.0\n", 0), 0u);
    EXPECT_NE(text.find("defaultPrim = \"World\""), std::string::npos);
    EXPECT_NE(text.find("metersPerUnit = 0.001\n"), std::string::npos);
    EXPECT_NE(text.find("upAxis = \"Y\""), std::string::npos);
    // The mesh: every position and triangle, flat normals, right-handed (CCW front), no
    // subdivision.
    EXPECT_EQ(stats.points, scene.positions.size());
    EXPECT_EQ(arrayLength(text, "point3f[] points"), scene.positions.size());
    EXPECT_EQ(arrayLength(text, "int[] faceVertexCounts"), scene.triangles.size());
    EXPECT_EQ(arrayLength(text, "int[] faceVertexIndices"), 3 * scene.triangles.size());
    EXPECT_EQ(arrayLength(text, "normal3f[] normals"), 3 * scene.triangles.size());
    EXPECT_NE(text.find("uniform token orientation = \"rightHanded\""), std::string::npos);
    EXPECT_NE(text.find("uniform token subdivisionScheme = \"none\""), std::string::npos);
    EXPECT_EQ(text.find("primvars:st"), std::string::npos);  // no UVs in the Cornell box
    EXPECT_EQ(text.find("primvars:vdb_bake:light"), std::string::npos);  // no light given
    // One material per scene material, one subset per material, a partition of the faces.
    // Assimp adds an unused DefaultMaterial, which is not written.
    ASSERT_EQ(scene.materials.size(), 5u);
    EXPECT_EQ(stats.materials, 4u);
    EXPECT_EQ(count(text, "def Material "), 4u);
    EXPECT_EQ(text.find("DefaultMaterial"), std::string::npos);
    EXPECT_EQ(stats.subsets, 4u);
    EXPECT_EQ(count(text, "def GeomSubset "), 4u);
    EXPECT_NE(text.find("subsetFamily:materialBind:familyType = \"partition\""), std::string::npos);
    size_t subsetFaces = 0;
    for (size_t p = text.find("int[] indices = ["); p != std::string::npos;
         p = text.find("int[] indices = [", p + 1))
        subsetFaces += arrayLength(text.substr(p), "int[] indices");
    EXPECT_EQ(subsetFaces, scene.triangles.size());
    for (const char* m : {"white", "red", "green", "light"}) {
        EXPECT_NE(text.find(std::string("def Material \"") + m + "\""), std::string::npos) << m;
        EXPECT_NE(text.find(std::string("rel material:binding = </World/Looks/") + m + ">"),
                  std::string::npos)
            << m;
    }
    EXPECT_NE(text.find("color3f inputs:diffuseColor = (0.725, 0.71, 0.68)"), std::string::npos);
    EXPECT_NE(text.find("color3f inputs:emissiveColor = (17, 12, 4)"), std::string::npos);
    // Lambert materials: the specular workflow with a black specular colour (no highlight).
    EXPECT_EQ(count(text, "color3f inputs:specularColor = (0, 0, 0)"), 4u);
    EXPECT_EQ(count(text, "int inputs:useSpecularWorkflow = 1"), 4u);
    // The volume: three fields, the .vdb relative to the stage's folder.
    EXPECT_NE(text.find("def Volume \"Bake\""), std::string::npos);
    for (const char* g : {"density", "emission", "color"})
        EXPECT_NE(text.find(std::string("rel field:") + g + " = </World/Bake/" + g + ">"),
                  std::string::npos)
            << g;
    EXPECT_EQ(count(text, "def OpenVDBAsset "), 3u);
    EXPECT_EQ(count(text, "asset filePath = @../cornell.vdb@"), 3u);
    EXPECT_NE(text.find("token fieldName = \"density\""), std::string::npos);
    EXPECT_EQ(count(text, "token fieldDataType = \"float3\""), 2u);
    EXPECT_EQ(count(text, "token fieldDataType = \"float\"\n"), 1u);
    EXPECT_EQ(count(text, "token vectorDataRoleHint = \"Color\""), 2u);
}

TEST(UsdExport, HoudiniStyleBakeNamesTheColourFieldCd) {
    TempDir dir;
    const std::string vdb = voxelizeCornell(dir, "houdini.vdb", GridStyle::Houdini);
    const UsdVolumeSource volume = usdVolumeOfBake(vdb);
    ASSERT_EQ(volume.fields.size(), 3u);
    EXPECT_EQ(volume.fields[0].gridName, "density");
    EXPECT_EQ(volume.fields[1].gridName, "emission");
    EXPECT_EQ(volume.fields[2].gridName, "Cd");
    EXPECT_FALSE(volume.fields[0].vector);
    EXPECT_TRUE(volume.fields[2].vector);
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const std::string usda = dir.path("houdini.usda");
    writeUsdStage(usda, usdMeshOfScene(scene), scene.materials, volume, {});
    const std::string text = readText(usda);
    EXPECT_NE(text.find("rel field:Cd = </World/Bake/Cd>"), std::string::npos);
    EXPECT_NE(text.find("token fieldName = \"Cd\""), std::string::npos);
    EXPECT_NE(text.find("asset filePath = @./houdini.vdb@"), std::string::npos);
}

TEST(UsdExport, PrimNamesAreSanitizedDeterministicallyAndUnique) {
    EXPECT_EQ(usdPrimName("wood grain"), "wood_grain");
    EXPECT_EQ(usdPrimName("1st"), "_1st");
    EXPECT_EQ(usdPrimName(""), "_");
    EXPECT_EQ(usdPrimName("m\xc3\xa4t/a:b"), "m__t_a_b");  // each non-identifier byte
    const std::vector<std::string> names{"wood grain",   "wood_grain", "wood grain",
                                         "wood_grain_2", "",           "Looks"};
    const std::vector<std::string> expected{
        "wood_grain", "wood_grain_2", "wood_grain_3", "wood_grain_2_2", "_", "Looks"};
    EXPECT_EQ(uniqueUsdPrimNames(names), expected);
    EXPECT_EQ(uniqueUsdPrimNames(names), uniqueUsdPrimNames(names));
    EXPECT_EQ(uniqueUsdPrimNames({"density", "x"}, {"density"}),
              (std::vector<std::string>{"density_2", "x"}));
}

TEST(UsdExport, StringsAndAssetPathsAreEscaped) {
    EXPECT_EQ(usdQuotedString("plain"), "\"plain\"");
    EXPECT_EQ(usdQuotedString("a\"b\\c\nd\te\x01"), "\"a\\\"b\\\\c\\nd\\te\\x01\"");
    EXPECT_EQ(usdQuotedString("m\xc3\xa4t"), "\"m\xc3\xa4t\"");  // UTF-8 kept
    EXPECT_EQ(usdQuotedString("bad\xff"), "\"bad\\xff\"");       // not UTF-8: escaped
    EXPECT_EQ(usdAssetLiteral("./a b.vdb", "f"), "@./a b.vdb@");
    EXPECT_EQ(usdAssetLiteral("./bake@2x.vdb", "f"), "@@@./bake@2x.vdb@@@");
    const auto refused = [](const std::string& path, const std::string& why) {
        try {
            usdAssetLiteral(path, "bake file");
            ADD_FAILURE() << path;
        } catch (const UsageError& e) {
            EXPECT_NE(std::string(e.what()).find("bake file '"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
        }
    };
    refused("./a\nb.vdb", "control character");
    refused("./a@@@b.vdb", "\"@@@\"");
    refused("./a\xff.vdb", "not UTF-8");
}

TEST(UsdExport, AssetPathsAreRelativeToTheStagesFolder) {
    TempDir dir;
    fs::create_directories(dir.path("a/b"));
    fs::create_directories(dir.path("c"));
    EXPECT_EQ(usdRelativeAssetPath(dir.path("a/x.vdb"), dir.path("a/s.usda")), "./x.vdb");
    EXPECT_EQ(usdRelativeAssetPath(dir.path("a/b/x.vdb"), dir.path("a/s.usda")), "./b/x.vdb");
    EXPECT_EQ(usdRelativeAssetPath(dir.path("c/x.vdb"), dir.path("a/b/s.usda")), "../../c/x.vdb");
    // A symbolic link to the stage's folder: the path is relative to where the folder is.
    fs::create_directory_symlink(dir.path("a/b"), dir.path("link"));
    EXPECT_EQ(usdRelativeAssetPath(dir.path("a/x.vdb"), dir.path("link/s.usda")), "../x.vdb");
}

// A quad with UVs, a textured material with an awkward name and file path, a material named
// like it, and baked light at the corners.
struct TexturedQuad {
    Scene scene;
    std::vector<glm::vec3> light;
};
TexturedQuad texturedQuad(const TempDir& dir) {
    TexturedQuad q;
    Scene& s = q.scene;
    s.materials.push_back(Material("wood \"grain\"\n1", glm::vec3(0.5f, 0.25f, 1.f)));
    s.materials.back().albedoTexture.file = dir.path("tex dir/wood grain@2x.png");
    s.materials.back().albedoTexture.wrapT = TextureRef::Wrap::Clamp;
    s.materials.push_back(Material("wood__grain__1", glm::vec3(0.2f), glm::vec3(1, 2, 3)));
    test::addQuad(s, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, 0);
    test::addQuad(s, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}, 1);
    for (size_t t = 0; t < s.triangles.size(); ++t) {
        std::array<glm::vec2, 3> uv;
        for (int k = 0; k < 3; ++k) uv[k] = glm::vec2(s.vertex(t, k));
        s.triangleUV.push_back(uv);
        for (int k = 0; k < 3; ++k) q.light.push_back(glm::vec3(float(t + 1), 1.f, 2.f));
    }
    return q;
}

UsdVolumeSource fakeVolume(const std::string& vdb) {
    return {vdb, {{"density", false, ""}, {"emission", true, "Color"}, {"color", true, "Color"}}};
}

TEST(UsdExport, TexturedMaterialsUvsAndBakedLight) {
    TempDir dir;
    const TexturedQuad q = texturedQuad(dir);
    UsdMeshArrays mesh = usdMeshOfScene(q.scene);
    mesh.cornerLight = q.light;
    const UsdExportStats stats = writeUsdStage(dir.path("q.usda"), mesh, q.scene.materials,
                                               fakeVolume(dir.path("q.vdb")), {});
    const std::string text = readText(dir.path("q.usda"));
    EXPECT_EQ(stats.textures, 1u);
    EXPECT_TRUE(stats.notes.empty());
    // Names: sanitized, unique, the original kept (escaped) in customData.
    EXPECT_NE(text.find("def Material \"wood__grain__1\""), std::string::npos);
    EXPECT_NE(text.find("def Material \"wood__grain__1_2\""), std::string::npos);
    EXPECT_NE(text.find("dictionary vdb_bake = {\n                    string name = \"wood "
                        "\\\"grain\\\"\\n1\""),
              std::string::npos);
    // The texture: relative, '@' in the name (triple-@ literal), the albedo as its scale.
    EXPECT_NE(text.find("asset inputs:file = @@@./tex dir/wood grain@2x.png@@@"),
              std::string::npos);
    EXPECT_NE(text.find("float4 inputs:scale = (0.5, 0.25, 1, 1)"), std::string::npos);
    EXPECT_NE(text.find("token inputs:wrapS = \"repeat\""), std::string::npos);
    EXPECT_NE(text.find("token inputs:wrapT = \"clamp\""), std::string::npos);
    EXPECT_NE(text.find("token inputs:sourceColorSpace = \"sRGB\""), std::string::npos);
    EXPECT_NE(text.find("color3f inputs:diffuseColor.connect = "
                        "</World/Looks/wood__grain__1/BaseColor.outputs:rgb>"),
              std::string::npos);
    EXPECT_NE(text.find("string inputs:varname = \"st\""), std::string::npos);
    EXPECT_EQ(arrayLength(text, "texCoord2f[] primvars:st"), 12u);
    EXPECT_NE(text.find("texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1),"), std::string::npos);
    // Baked light and displayColor = albedo x light, both per corner.
    EXPECT_EQ(arrayLength(text, "color3f[] primvars:vdb_bake:light"), 12u);
    EXPECT_NE(text.find("color3f[] primvars:vdb_bake:light = [(1, 1, 2), (1, 1, 2)"),
              std::string::npos);
    EXPECT_NE(text.find("color3f[] primvars:displayColor = [(0.5, 0.25, 2),"), std::string::npos);
    EXPECT_EQ(count(text, "interpolation = \"faceVarying\""), 4u);  // normals, st, light, colour
    // Two subsets of two faces each.
    EXPECT_EQ(stats.subsets, 2u);
    EXPECT_EQ(count(text, "int[] indices = [0, 1]"), 1u);
    EXPECT_EQ(count(text, "int[] indices = [2, 3]"), 1u);
}

TEST(UsdExport, WhatDoesNotTranslateIsNotedNamingTheMaterial) {
    TempDir dir;
    Scene s = test::makeScene({{glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)},
                               {glm::vec3(0, 0, 1), glm::vec3(1, 0, 1), glm::vec3(0, 1, 1)}});
    s.triangleMaterial[1] = 1;
    s.materials[0].albedoTexture.file = "scene.glb:texture0.png";
    s.materials[0].albedoTexture.embedded = std::make_shared<const std::string>("png bytes");
    Material metal("metal", glm::vec3(0.9f), glm::vec3(2.f));
    metal.metallic = 1.f;
    metal.roughness = 0.25f;
    metal.metallicRoughnessTexture.file = dir.path("mr.png");
    metal.emissionTexture.file = dir.path("e.png");
    s.materials.push_back(metal);
    const UsdExportStats stats = writeUsdStage(dir.path("t.usda"), usdMeshOfScene(s), s.materials,
                                               fakeVolume(dir.path("t.vdb")), {});
    const std::vector<std::string> expected{
        "material 'm': its base-colour texture scene.glb:texture0.png is embedded in the scene "
        "file; the USD material has its albedo factor only",
        "material 'metal': its metallic-roughness map is not written (the USD material has the "
        "factors)",
        "material 'metal': its emission texture is not written (the USD material has the "
        "emission factor)"};
    EXPECT_EQ(stats.notes, expected);
    EXPECT_EQ(stats.textures, 0u);
    const std::string text = readText(dir.path("t.usda"));
    EXPECT_EQ(text.find("UsdUVTexture"), std::string::npos);
    EXPECT_NE(text.find("color3f inputs:diffuseColor = (0.5, 0.5, 0.5)"), std::string::npos);
    // A non-Lambert material: the metallic workflow with its factors.
    EXPECT_NE(text.find("float inputs:metallic = 1\n"), std::string::npos);
    EXPECT_NE(text.find("float inputs:roughness = 0.25\n"), std::string::npos);
    EXPECT_NE(text.find("float inputs:ior = 1.5\n"), std::string::npos);
}

TEST(UsdExport, OneMaterialIsBoundOnTheMeshWithoutSubsets) {
    TempDir dir;
    Scene s = test::makeScene({{glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    s.materials.push_back(Material("unused"));
    const UsdExportStats stats = writeUsdStage(dir.path("t.usda"), usdMeshOfScene(s), s.materials,
                                               fakeVolume(dir.path("t.vdb")), {});
    const std::string text = readText(dir.path("t.usda"));
    EXPECT_EQ(stats.subsets, 0u);
    EXPECT_EQ(stats.materials, 1u);  // "unused" is not written
    EXPECT_EQ(text.find("unused"), std::string::npos);
    EXPECT_EQ(text.find("GeomSubset"), std::string::npos);
    EXPECT_NE(text.find("    rel material:binding = </World/Looks/m>"), std::string::npos);
    EXPECT_NE(text.find("normal3f[] normals = [(0, 0, 1), (0, 0, 1), (0, 0, 1)]"),
              std::string::npos);
}

// The message of the error @p fn throws, which must be of type E.
template <typename E, typename Fn>
std::string messageOf(Fn&& fn) {
    try {
        fn();
    } catch (const E& e) {
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "other exception: " << e.what();
        return e.what();
    }
    ADD_FAILURE() << "nothing thrown";
    return {};
}

TEST(UsdExport, AnUnwritableOutputIsRefusedNamingTheFileAndLeavesNoFile) {
    TempDir dir;
    const Scene s = test::makeScene({{glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    const auto write = [&](const std::string& path) {
        return [&, path] {
            writeUsdStage(path, usdMeshOfScene(s), s.materials, fakeVolume(dir.path("t.vdb")), {});
        };
    };
    // A missing folder.
    const std::string missing = dir.path("no/such/dir/t.usda");
    std::string msg = messageOf<InputError>(write(missing));
    EXPECT_EQ(msg.rfind(missing + ": ", 0), 0u) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_FALSE(fs::exists(dir.path("no")));
    // A directory in the output's place (a usage error: the name is not a file name).
    fs::create_directories(dir.path("isdir.usda"));
    msg = messageOf<UsageError>(write(dir.path("isdir.usda")));
    EXPECT_NE(msg.find(dir.path("isdir.usda")), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    EXPECT_TRUE(fs::is_directory(dir.path("isdir.usda")));
    // A device that fills up: never written through (a rename would replace the node).
    msg = messageOf<InputError>(write("/dev/full"));
    EXPECT_NE(msg.find("/dev/full"), std::string::npos) << msg;
    // Nothing but the directory made above was left in the folder (no temporary file).
    EXPECT_EQ(std::distance(fs::directory_iterator(dir.path("")), fs::directory_iterator()), 1);
}

TEST(UsdExport, InconsistentArraysAndBadPathsAreRefusedBeforeAnyFile) {
    TempDir dir;
    const std::string out = dir.path("t.usda");
    Scene s = test::makeScene({{glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    const auto write = [&](const UsdMeshArrays& mesh, const std::vector<Material>& mats,
                           const UsdVolumeSource& vol) {
        return [&, mesh, vol] { writeUsdStage(out, mesh, mats, vol, {}); };
    };
    UsdMeshArrays mesh = usdMeshOfScene(s);
    std::vector<uint32_t> badMaterial{3};
    UsdMeshArrays m1 = mesh;
    m1.triangleMaterial = badMaterial;
    EXPECT_EQ(messageOf<UsageError>(write(m1, s.materials, fakeVolume(dir.path("t.vdb")))),
              "USD export: triangle 0 has material 3 of 1");
    std::vector<glm::vec3> twoLights(2, glm::vec3(1));
    UsdMeshArrays m2 = mesh;
    m2.cornerLight = twoLights;
    EXPECT_EQ(messageOf<UsageError>(write(m2, s.materials, fakeVolume(dir.path("t.vdb")))),
              "USD export: 2 corner lights for 1 triangles (3 per triangle)");
    std::vector<glm::vec3> nanLight(3, glm::vec3(std::nanf("")));
    UsdMeshArrays m3 = mesh;
    m3.cornerLight = nanLight;
    EXPECT_EQ(messageOf<UsageError>(write(m3, s.materials, fakeVolume(dir.path("t.vdb")))),
              "USD export: corner light 0 is not finite");
    std::vector<std::array<uint32_t, 3>> badTri{{0, 1, 7}};
    UsdMeshArrays m4 = mesh;
    m4.triangles = badTri;
    EXPECT_EQ(messageOf<UsageError>(write(m4, s.materials, fakeVolume(dir.path("t.vdb")))),
              "USD export: triangle 0 references point 7 of 3");
    // A bake file whose name cannot be a USD asset path.
    EXPECT_NE(messageOf<UsageError>(write(mesh, s.materials, fakeVolume(dir.path("a\nb.vdb"))))
                  .find("bake file '"),
              std::string::npos);
    // A texture path with a control character names the material.
    std::vector<Material> mats = s.materials;
    mats[0].albedoTexture.file = dir.path("t\x01.png");
    EXPECT_NE(messageOf<UsageError>(write(mesh, mats, fakeVolume(dir.path("t.vdb"))))
                  .find("texture of material 'm'"),
              std::string::npos);
    EXPECT_FALSE(fs::exists(out));
    EXPECT_TRUE(fs::is_empty(dir.path("")));
}

TEST(UsdExport, AnInterruptedExportLeavesNoFile) {
    TempDir dir;
    const Scene s = test::makeScene({{glm::vec3(0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0)}});
    Interrupter stop;
    stop.interrupt();
    EXPECT_THROW(writeUsdStage(dir.path("t.usda"), usdMeshOfScene(s), s.materials,
                               fakeVolume(dir.path("t.vdb")), {}, &stop),
                 Interrupted);
    EXPECT_TRUE(fs::is_empty(dir.path("")));
}

TEST(UsdExport, AFileWithoutDisplayGridsIsRefused) {
    TempDir dir;
    // Not a VDB file at all.
    const std::string text = dir.write("not.vdb", "hello");
    EXPECT_NE(messageOf<InputError>([&] { usdVolumeOfBake(text); }).find(text + ": "),
              std::string::npos);
    // A VDB without vdb_bake's display-grid metadata (a kd-tree photon map has none either).
    openvdb::initialize();
    auto grid = openvdb::FloatGrid::create();
    grid->setName("density");
    openvdb::io::File(dir.path("plain.vdb")).write({grid});
    const std::string msg = messageOf<InputError>([&] { usdVolumeOfBake(dir.path("plain.vdb")); });
    EXPECT_EQ(msg.rfind(dir.path("plain.vdb") + ": has no display grids", 0), 0u) << msg;
}

}  // namespace
}  // namespace vdb_bake
