// Base-colour textures (scene/texture.h): UV orientation from OBJ+MTL and from a .glb with an
// embedded PNG, the colour space, the albedo they give the renderer (radiance = albedo/pi E,
// analytic under a point light) and the photon bounces (a constant texture c bakes exactly as
// albedo c; a checker as its mean), the content hash, and the errors by message.
#include "vdb_bake/scene/texture.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "integration/cli_run.h"
#include "test_util.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using test::TempDir;

// Writes an 8-bit RGB PNG; @p rgb holds rows top to bottom.
void writePng(const std::string& path, int w, int h, const std::vector<unsigned char>& rgb) {
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::UINT8);
    ASSERT_TRUE(out->open(path, spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgb.data()));
    out->close();
}

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// 2x2 image: top row red, green; bottom row blue, white.
void writeCornerPng(const std::string& path) {
    writePng(path, 2, 2, {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255});
}

// The unit quad z = 0, [0,1]^2, facing +z, with texture coordinates (u, v) = (x, y) (v up) in
// the OBJ; a textured material from its .mtl.
std::string writeQuadObj(const TempDir& dir, const std::string& mapKd, bool withUV = true) {
    dir.write("quad.mtl", "newmtl tex\nKd 1 1 1\n" + (mapKd.empty() ? "" : "map_Kd " + mapKd + "\n"));
    std::string obj = "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
    if (withUV) obj += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
    else obj += "usemtl tex\nf 1 2 3\nf 1 3 4\n";
    return dir.write("quad.obj", obj);
}

// The same quad as a .glb with @p png embedded as its baseColorTexture; glTF's UVs run down the
// image, so (u, v_gltf) = (x, 1 - y). @p extraTextureInfo is merged into baseColorTexture.
std::string writeQuadGlb(const TempDir& dir, const std::string& png,
                         const nlohmann::json& extraTextureInfo = nlohmann::json::object()) {
    std::string bin;
    auto put = [&](const void* p, size_t n) { bin.append(static_cast<const char*>(p), n); };
    const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
    const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
    put(pos, sizeof pos);
    put(uv, sizeof uv);
    put(idx, sizeof idx);
    const size_t imageAt = bin.size();
    bin += png;
    while (bin.size() % 4) bin.push_back('\0');
    nlohmann::json tex = {{"index", 0}};
    tex.update(extraTextureInfo);
    nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}},
                                      {"indices", 2}, {"material", 0}}}}}}},
        {"materials", {{{"name", "tex"},
                        {"pbrMetallicRoughness", {{"baseColorTexture", tex},
                                                  {"baseColorFactor", {1, 1, 1, 1}},
                                                  {"metallicFactor", 0}}}}}},
        {"textures", {{{"source", 0}}}},
        {"images", {{{"bufferView", 3}, {"mimeType", "image/png"}}}},
        {"buffers", {{{"byteLength", bin.size()}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                         {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 32}},
                         {{"buffer", 0}, {"byteOffset", 80}, {"byteLength", 12}},
                         {{"buffer", 0}, {"byteOffset", imageAt}, {"byteLength", png.size()}}}},
        {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
                        {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
                       {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
                       {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
    };
    if (extraTextureInfo.contains("extensions")) j["extensionsUsed"] = {"KHR_texture_transform"};
    std::string js = j.dump();
    while (js.size() % 4) js.push_back(' ');
    std::string glb;
    auto u32 = [&](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    glb += "glTF";
    u32(2);
    u32(uint32_t(12 + 8 + js.size() + 8 + bin.size()));
    u32(uint32_t(js.size()));
    u32(0x4E4F534Au);
    glb += js;
    u32(uint32_t(bin.size()));
    u32(0x004E4942u);
    glb += bin;
    return dir.write("quad.glb", glb);
}

// Albedo the scene's texture gives the surface point (x, y, 0), through Embree's hit.
glm::vec3 albedoAt(const Scene& s, float x, float y) {
    EmbreeScene rt(s);
    const Hit h = rt.intersect(glm::vec3(x, y, 1.f), glm::vec3(0.f, 0.f, -1.f));
    EXPECT_TRUE(h.valid());
    return surfaceAlbedo(s, h.triangle, h.u, h.v);
}

void expectCorners(const Scene& s, const std::string& what) {
    const struct {
        float x, y;
        glm::vec3 rgb;
    } cases[] = {{0.25f, 0.75f, {1, 0, 0}},  // image top-left: red
                 {0.75f, 0.75f, {0, 1, 0}},  // top-right: green
                 {0.25f, 0.25f, {0, 0, 1}},  // bottom-left: blue
                 {0.75f, 0.25f, {1, 1, 1}},  // bottom-right: white
                 {0.10f, 0.60f, {1, 0, 0}},
                 {0.90f, 0.40f, {1, 1, 1}}};
    for (const auto& c : cases) {
        const glm::vec3 a = albedoAt(s, c.x, c.y);
        for (int k = 0; k < 3; ++k)
            EXPECT_EQ(a[k], c.rgb[k]) << what << " at (" << c.x << ", " << c.y << ") channel " << k;
    }
}

TEST(Texture, ObjMapKdIsUprightAndRelativeToTheObj) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const Scene s = loadScene(writeQuadObj(dir, "corners.png"));
    ASSERT_TRUE(s.materials[s.triangleMaterial[0]].isTextured());  // Assimp's OBJ material 0 is its default
    ASSERT_EQ(s.triangleUV.size(), s.triangleCount());
    expectCorners(s, "obj");
}

// The texture is read while the job runs (tiles on demand), so an output over it is refused
// before any work, as one over the scene or a mesh file, and the image is left as it was; the
// same for the OBJ's .mtl.
TEST(Texture, OutputOverATextureIsRefused) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    writeQuadObj(dir, "corners.png");
    dir.write("s.json", R"({"meshes": [{"file": "quad.obj", "material": {"albedo_texture": "corners.png"}}],
                           "point_lights": [{"position": [0.5, 0.5, 1], "power": 10}]})");
    const std::string png = readBytes(dir.path("corners.png")), mtl = readBytes(dir.path("quad.mtl"));
    const std::string view = " --eye 0.5,0.5,3 --target 0.5,0.5,0 --width 8 --height 8 --spp 1";
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"render @quad.obj --mode path" + view + " -o @corners.png",
         "-o: @corners.png is also the texture of material 'tex'"},
        {"render @s.json --mode path" + view + " -o @o.exr -o @corners.png",
         "-o: @corners.png is also the texture of material 'DefaultMaterial'"},
        {"bake @s.json --photons 1000 -o @b.vdb --stats @corners.png",
         "--stats: @corners.png is also the texture of material 'DefaultMaterial'"},
        {"bake @quad.obj --photons 1000 -o @b.vdb --stats @quad.mtl",
         "--stats: @quad.mtl is also a material file (.mtl) of the scene"},
    };
    for (const auto& c : cases) {
        std::string a = c.args, m = c.message;
        for (size_t pos; (pos = a.find("@")) != std::string::npos;) a.replace(pos, 1, dir.path(""));
        for (size_t pos; (pos = m.find("@")) != std::string::npos;) m.replace(pos, 1, dir.path(""));
        const test::CmdResult r = test::run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_NE(r.err.find(m), std::string::npos) << a << "\nstderr: " << r.err << "\nexpected: " << m;
        EXPECT_EQ(readBytes(dir.path("corners.png")), png) << a;
        EXPECT_EQ(readBytes(dir.path("quad.mtl")), mtl) << a;
        EXPECT_FALSE(test::fileExists(dir.path("o.exr"))) << a;
        EXPECT_FALSE(test::fileExists(dir.path("b.vdb"))) << a;
    }
}

TEST(Texture, GlbEmbeddedPngIsUprightAndReadFromMemory) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const std::string png = readBytes(dir.path("corners.png"));
    const std::string glb = writeQuadGlb(dir, png);
    std::filesystem::remove(dir.path("corners.png"));  // only the bytes inside the .glb remain
    const Scene s = loadScene(glb);
    ASSERT_TRUE(s.materials[0].isTextured());
    EXPECT_TRUE(s.materials[0].albedoTexture.embedded);
    expectCorners(s, "glb");
}

TEST(Texture, IntegerTexelsAreSrgbDecodedAndTheMeanIsLinear) {
    TempDir dir;
    // One row: 0, 128, 255 grey.
    writePng(dir.path("grey.png"), 3, 1, {0, 0, 0, 128, 128, 128, 255, 255, 255});
    const Scene s = loadScene(writeQuadObj(dir, "grey.png"));
    const float mid = srgbToLinear(128.f / 255.f);
    EXPECT_NEAR(mid, 0.21586f, 1e-4f);  // IEC 61966-2-1
    EXPECT_EQ(albedoAt(s, 0.1f, 0.5f).x, 0.f);
    EXPECT_NEAR(albedoAt(s, 0.5f, 0.5f).y, mid, 1e-6f);
    EXPECT_EQ(albedoAt(s, 0.9f, 0.5f).z, 1.f);
    EXPECT_NEAR(meanAlbedo(s, s.triangleMaterial[0]).x, (0.f + mid + 1.f) / 3.f, 1e-6f);
}

TEST(Texture, UntexturedSceneKeepsNoUVs) {
    TempDir dir;
    const Scene s = loadScene(writeQuadObj(dir, ""));  // vt lines, no map_Kd
    EXPECT_FALSE(s.materials[s.triangleMaterial[0]].isTextured());
    EXPECT_TRUE(s.triangleUV.empty());
    EXPECT_EQ(s.textures, nullptr);
}

TEST(Texture, ContentHashFollowsThePixelsNotThePath) {
    TempDir dir;
    const std::string obj = writeQuadObj(dir, "t.png");
    writePng(dir.path("t.png"), 1, 1, {10, 20, 30});
    const uint64_t h1 = loadScene(obj).contentHash();
    EXPECT_EQ(loadScene(obj).contentHash(), h1);
    writePng(dir.path("t.png"), 1, 1, {10, 20, 31});
    EXPECT_NE(loadScene(obj).contentHash(), h1);
    // And the untextured quad hashes differently from the textured one.
    EXPECT_NE(loadScene(writeQuadObj(dir, "")).contentHash(), h1);
}

// ---- errors, by message --------------------------------------------------------------------

std::string loadError(const std::string& path) {
    try {
        loadScene(path);
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(Texture, MissingTextureFileIsNamed) {
    TempDir dir;
    const std::string msg = loadError(writeQuadObj(dir, "nowhere.png"));
    EXPECT_NE(msg.find("missing texture file"), std::string::npos) << msg;
    EXPECT_NE(msg.find("nowhere.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("map_Kd"), std::string::npos) << msg;
}

TEST(Texture, CorruptImageIsNamed) {
    TempDir dir;
    dir.write("bad.png", "this is not a PNG file at all, just text");
    const std::string msg = loadError(writeQuadObj(dir, "bad.png"));
    EXPECT_NE(msg.find("bad.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("cannot read"), std::string::npos) << msg;
}

TEST(Texture, TruncatedPngIsRefusedAtLoad) {
    TempDir dir;
    std::vector<unsigned char> noise(64 * 64 * 3);
    for (size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<unsigned char>((i * 2654435761u) >> 13);
    writePng(dir.path("full.png"), 64, 64, noise);
    const std::string bytes = readBytes(dir.path("full.png"));
    dir.write("cut.png", bytes.substr(0, bytes.size() / 2));
    const std::string msg = loadError(writeQuadObj(dir, "cut.png"));
    EXPECT_NE(msg.find("cut.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("cannot read"), std::string::npos) << msg;
}

TEST(Texture, TextureOnAMeshWithoutUVsIsNamed) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const std::string msg = loadError(writeQuadObj(dir, "corners.png", /*withUV=*/false));
    EXPECT_NE(msg.find("no texture coordinates"), std::string::npos) << msg;
    EXPECT_NE(msg.find("corners.png"), std::string::npos) << msg;
}

TEST(Texture, JsonAlbedoTextureOnAMeshWithoutUVsIsNamed) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    writeQuadObj(dir, "", /*withUV=*/false);
    const std::string json = dir.write(
        "s.json", R"({"meshes": [{"file": "quad.obj", "material": {"albedo_texture": "corners.png"}}]})");
    const std::string msg = loadError(json);
    EXPECT_NE(msg.find("without texture coordinates"), std::string::npos) << msg;
    EXPECT_NE(msg.find("corners.png"), std::string::npos) << msg;
}

TEST(Texture, JsonAlbedoTextureMissingFileIsNamed) {
    TempDir dir;
    writeQuadObj(dir, "");
    const std::string json = dir.write(
        "s.json", R"({"meshes": [{"file": "quad.obj", "material": {"albedo_texture": "gone.png"}}]})");
    const std::string msg = loadError(json);
    EXPECT_NE(msg.find("meshes[0].material.albedo_texture"), std::string::npos) << msg;
    EXPECT_NE(msg.find("missing texture file"), std::string::npos) << msg;
    EXPECT_NE(msg.find("gone.png"), std::string::npos) << msg;
}

TEST(Texture, JsonAlbedoTextureTexturesAnObjWithUVs) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    writeQuadObj(dir, "");
    const Scene s = loadScene(dir.write(
        "s.json", R"({"meshes": [{"file": "quad.obj", "material": {"albedo_texture": "corners.png"}}]})"));
    expectCorners(s, "json override");
}

TEST(Texture, KhrTextureTransformIsRefusedByName) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const nlohmann::json extra = {
        {"extensions", {{"KHR_texture_transform", {{"offset", {0.5, 0}}, {"scale", {2, 2}}}}}}};
    const std::string msg = loadError(writeQuadGlb(dir, readBytes(dir.path("corners.png")), extra));
    EXPECT_NE(msg.find("KHR_texture_transform"), std::string::npos) << msg;
}

// ---- the albedo in the renderer and the photon pass -----------------------------------------

// The unit quad at z = 0 (UV = xy) of material 0, textured by @p png with factor @p factor.
Scene texturedQuad(const std::string& png, float factor) {
    Scene s;
    Material m{"tex", glm::vec3(factor), glm::vec3(0.f)};
    m.albedoTexture = textureFile(png, "test: ");
    s.materials.push_back(m);
    test::addQuad(s, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, 0);
    s.triangleUV = {{glm::vec2(0, 0), glm::vec2(1, 0), glm::vec2(1, 1)},
                    {glm::vec2(0, 0), glm::vec2(1, 1), glm::vec2(0, 1)}};
    s.sourcePath = "quad";
    return s;
}

OctreeCache bake(const Scene& s, int resolution, uint64_t photons) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    OctreeCache cache = voxelize(s, vo);
    PhotonOptions po;
    po.photons = photons;
    po.seed = 5;
    bakePhotons(s, cache, po);
    return cache;
}

// A point light of power phi at (0.5, 0.5, h) over the quad; a camera straight down at it.
TEST(Texture, RadianceOnEachThirdIsTextureAlbedoOverPiTimesE) {
    TempDir dir;
    writePng(dir.path("thirds.png"), 3, 1, {0, 0, 0, 128, 128, 128, 255, 255, 255});
    const float factor = 0.8f, phi = 10.f, h = 0.6f;
    Scene s = texturedQuad(dir.path("thirds.png"), factor);
    s.pointLights.push_back({glm::vec3(0.5f, 0.5f, h), glm::vec3(phi)});
    openSceneTextures(s);
    Scene flat = s;  // the same quad untextured, albedo = factor
    flat.materials[0].albedoTexture = TextureRef{};
    openSceneTextures(flat);

    const OctreeCache cache = bake(s, 32, 100000);
    EmbreeScene rt(s), rtFlat(flat);
    LightSet lights(s);
    Camera cam;
    cam.eye = glm::vec3(0.5f, 0.5f, 2.f);
    cam.target = glm::vec3(0.5f, 0.5f, 0.f);
    cam.fovDegrees = float(2.0 * std::atan(0.25) * 180.0 / kPi);  // the quad fills the image
    const int n = 30;
    PinholeCamera camera(cam, n, n);
    const float third[3] = {0.f, srgbToLinear(128.f / 255.f), 1.f};
    for (RenderMode mode : {RenderMode::Gather, RenderMode::Direct}) {
        RenderOptions o;
        o.mode = mode;
        o.width = o.height = n;
        // 64 stratified samples per pixel: their mean E is the pixel's to ~0.5 %.
        o.spp = o.shadeSpp = 64;
        o.gatherRays = 1;
        const Image img = renderImage(rt, lights, &cache, camera, o);
        const Image ref = renderImage(rtFlat, lights, &cache, camera, o);
        int checked = 0;
        for (int y = 2; y < n - 2; ++y)
            for (int x = 0; x < n; ++x) {
                // Where the pixel centre's ray meets the quad (the +x world axis runs either way
                // across the image: found from the camera, not assumed).
                const glm::vec3 d = camera.direction(float(x) + 0.5f, float(y) + 0.5f);
                const glm::vec3 p = cam.eye + (cam.eye.z / -d.z) * d;
                const int region = int(std::floor(p.x * 3.f));
                const float edge = std::abs(p.x * 3.f - std::round(p.x * 3.f));
                if (region < 0 || region > 2 || edge < 0.1f) continue;  // pixels across an edge
                const size_t i = (size_t(y) * n + size_t(x)) * 3;
                if (mode == RenderMode::Gather) {
                    // Gather rays from a lone plane meet nothing: E is the light's alone, and the
                    // shadow ray to a point light is exact, E = phi cos / (4 pi r^2).
                    const glm::vec3 r = s.pointLights[0].position - p;
                    const double r2 = double(glm::dot(r, r));
                    const double E = phi * (h / std::sqrt(r2)) / (4.0 * kPi * r2);
                    const double L = factor * third[region] / kPi * E;
                    EXPECT_NEAR(img.rgb[i], L, 0.015 * L + 1e-9) << "pixel " << x << "," << y;
                } else {
                    // Direct view: albedo/pi times the cache's E, the same E as the untextured
                    // render's, whose albedo is the factor: the ratio is the texel.
                    EXPECT_NEAR(img.rgb[i], ref.rgb[i] * third[region], 1e-6f * ref.rgb[i] + 1e-12)
                        << "pixel " << x << "," << y;
                }
                ++checked;
            }
        EXPECT_GT(checked, n * n / 2) << renderModeName(mode);
    }
    // Deterministic at any thread count.
    auto at = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        RenderOptions o;
        o.width = o.height = 16;
        o.spp = 2;
        return renderImage(rt, lights, &cache, camera, o).rgb;
    };
    EXPECT_EQ(at(1), at(2));
}

// Two facing planes: a floor (untextured, albedo 0.5) and a wall above it, lit by a point light
// between them; photons reflected by the wall light the floor.
Scene twoPlanes(const std::string& png, float wallAlbedo, bool textured) {
    Scene s;
    s.materials.push_back(Material{"floor", glm::vec3(0.5f), glm::vec3(0.f)});
    Material wall{"wall", glm::vec3(wallAlbedo), glm::vec3(0.f)};
    if (textured) wall.albedoTexture = textureFile(png, "test: ");
    s.materials.push_back(wall);
    test::addQuad(s, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, 0);  // floor z = 0, faces +z
    test::addQuad(s, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}, 1);  // ceiling z = 1, faces -z
    const float nan = std::nanf("");
    const std::array<glm::vec2, 3> none{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
    s.triangleUV = {none, none,
                    {glm::vec2(0, 0), glm::vec2(0, 1), glm::vec2(1, 1)},
                    {glm::vec2(0, 0), glm::vec2(1, 1), glm::vec2(1, 0)}};
    s.pointLights.push_back({glm::vec3(0.5f, 0.5f, 0.5f), glm::vec3(3.f)});
    s.sourcePath = "two planes";
    openSceneTextures(s);
    return s;
}

TEST(Texture, ConstantTextureBakesBitIdenticallyToItsAlbedo) {
    TempDir dir;
    writePng(dir.path("c.png"), 4, 4, std::vector<unsigned char>(48, 180));
    const Scene textured = twoPlanes(dir.path("c.png"), 1.f, true);
    const float c = textured.textures->lookup(1, 0.3f, 0.6f).x;
    EXPECT_NEAR(c, srgbToLinear(180.f / 255.f), 1e-6f);
    const Scene flat = twoPlanes("", c, false);
    std::vector<openvdb::Vec3f> albedoT, albedoF;
    VoxelizeOptions vo;
    vo.resolution = 16;
    OctreeCache a = voxelize(textured, vo, nullptr, &albedoT);
    OctreeCache b = voxelize(flat, vo, nullptr, &albedoF);
    PhotonOptions po;
    po.photons = 50000;
    bakePhotons(textured, a, po);
    bakePhotons(flat, b, po);
    ASSERT_EQ(a.clusters().size(), b.clusters().size());
    EXPECT_TRUE(a.clusters() == b.clusters());  // every bit of irradiance and weight
    EXPECT_EQ(albedoT, albedoF);                // the display albedo: the texture's mean
    EXPECT_NE(a.info.sceneHash, b.info.sceneHash);
}

TEST(Texture, CheckerWallReflectsAsItsMeanAlbedo) {
    // 16x16 checker of black and white: linear mean 0.5. The floor's indirect light (its total
    // irradiance minus that under a black wall) must match a plain wall of albedo 0.5 within
    // the noise. Measured: +2.1 % at 4e5 photons, -0.5 % at 3.2e6 (the difference shrinks as
    // noise does, so no bias is visible); tolerance 2.5 % at 3.2e6.
    TempDir dir;
    std::vector<unsigned char> px;
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x)
            for (int k = 0; k < 3; ++k) px.push_back((x + y) % 2 ? 255 : 0);
    writePng(dir.path("checker.png"), 16, 16, px);
    auto floorPower = [&](const Scene& s) {
        OctreeCache cache = bake(s, 16, 3200000);
        double sum = 0.0;
        // Sum E * area over the clusters of the voxels below z = 0.5 (the floor's).
        for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
            const openvdb::Vec3d w = cache.transform().indexToWorld(it.getCoord());
            if (w.z() > 0.5) continue;
            for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cache.clusters()[size_t(i)].next) {
                const Cluster& cl = cache.clusters()[size_t(i)];
                for (int side = 0; side < 2; ++side) sum += double(cl.irradiance[side].x()) * cl.area;
            }
        }
        return sum;
    };
    const double black = floorPower(twoPlanes("", 0.f, false));
    const double flat = floorPower(twoPlanes("", 0.5f, false)) - black;
    const double checker = floorPower(twoPlanes(dir.path("checker.png"), 1.f, true)) - black;
    std::printf("floor indirect: plain 0.5 wall %.5f, checker wall %.5f (%.2f%%)\n", flat, checker,
                100.0 * (checker / flat - 1.0));
    EXPECT_GT(flat, 0.0);
    EXPECT_NEAR(checker, flat, 0.025 * flat);
}

}  // namespace
}  // namespace vdb_bake
