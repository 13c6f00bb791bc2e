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
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include <OpenImageIO/imagecache.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/texture.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "integration/cli_run.h"
#include "vdb_bake/pipeline/memory_estimate.h"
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

// The quad's positions, glTF UVs and indices (three buffer views: 48, 32 and 12 bytes).
std::string quadGeometry() {
    std::string bin;
    auto put = [&](const void* p, size_t n) { bin.append(static_cast<const char*>(p), n); };
    const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float uv[8] = {0, 1, 1, 1, 1, 0, 0, 0};
    const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
    put(pos, sizeof pos);
    put(uv, sizeof uv);
    put(idx, sizeof idx);
    return bin;
}

// The quad's glTF document: material "tex" with @p texInfo as its baseColorTexture, @p image its
// one image, @p buffer its one buffer (holding quadGeometry() first) and, unless null,
// @p imageView a fourth buffer view.
nlohmann::json quadGltfJson(const nlohmann::json& texInfo, const nlohmann::json& image,
                            const nlohmann::json& buffer, const nlohmann::json& imageView = nullptr) {
    nlohmann::json views = {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                            {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 32}},
                            {{"buffer", 0}, {"byteOffset", 80}, {"byteLength", 12}}};
    if (!imageView.is_null()) views.push_back(imageView);
    return {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}},
                                      {"indices", 2}, {"material", 0}}}}}}},
        {"materials", {{{"name", "tex"},
                        {"pbrMetallicRoughness", {{"baseColorTexture", texInfo},
                                                  {"baseColorFactor", {1, 1, 1, 1}},
                                                  {"metallicFactor", 0}}}}}},
        {"textures", {{{"source", 0}}}},
        {"images", {image}},
        {"buffers", {buffer}},
        {"bufferViews", views},
        {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
                        {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
                       {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
                       {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
    };
}

// The same quad as a .glb with @p png embedded as its baseColorTexture; glTF's UVs run down the
// image, so (u, v_gltf) = (x, 1 - y). @p extraTextureInfo is merged into baseColorTexture.
std::string writeQuadGlb(const TempDir& dir, const std::string& png,
                         const nlohmann::json& extraTextureInfo = nlohmann::json::object()) {
    std::string bin = quadGeometry();
    const size_t imageAt = bin.size();
    bin += png;
    while (bin.size() % 4) bin.push_back('\0');
    nlohmann::json tex = {{"index", 0}};
    tex.update(extraTextureInfo);
    nlohmann::json j = quadGltfJson(tex, {{"bufferView", 3}, {"mimeType", "image/png"}},
                                    {{"byteLength", bin.size()}},
                                    {{"buffer", 0}, {"byteOffset", imageAt}, {"byteLength", png.size()}});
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
    // Hashed in pieces: the same FNV-1a as hashBytes over the whole file.
    const std::string bytes = readBytes(dir.path("t.png"));
    EXPECT_EQ(textureFile(dir.path("t.png"), "").contentHash, hashBytes(bytes.data(), bytes.size()));
    std::string big(5 << 19, '\0');  // 2.5 pieces
    for (size_t i = 0; i < big.size(); ++i) big[i] = char((i * 2654435761u) >> 11);
    dir.write("big.bin", big);
    EXPECT_EQ(textureFile(dir.path("big.bin"), "").contentHash, hashBytes(big.data(), big.size()));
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

// The bytes of a 64x64 PNG of noise (which compresses badly, so its data is long), written as
// full.png in @p dir.
std::string noisePngBytes(const TempDir& dir) {
    std::vector<unsigned char> noise(64 * 64 * 3);
    for (size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<unsigned char>((i * 2654435761u) >> 13);
    writePng(dir.path("full.png"), 64, 64, noise);
    return readBytes(dir.path("full.png"));
}

TEST(Texture, TruncatedPngIsRefusedAtLoad) {
    TempDir dir;
    const std::string bytes = noisePngBytes(dir);
    dir.write("cut.png", bytes.substr(0, bytes.size() / 2));
    const std::string msg = loadError(writeQuadObj(dir, "cut.png"));
    EXPECT_NE(msg.find("cut.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("cannot read"), std::string::npos) << msg;
}

// libpng's own handlers print "libpng error: ..." to stderr before OIIO reports the failure: a
// broken texture gave two lines where the error is one (issue #28's sweep: a PNG cut after 200
// bytes, "libpng error: tEXt: Read error: hit end of file", even with --quiet). The image module
// folds libpng's line into the one error (util/image_codec_oiio.cpp).
TEST(Texture, ABrokenPngIsOneErrorLine) {
    TempDir dir;
    const std::string bytes = noisePngBytes(dir);
    for (const size_t cut : {size_t(45), size_t(200), bytes.size() / 2}) {
        dir.write("cut.png", bytes.substr(0, cut));
        writeQuadObj(dir, "cut.png");
        const test::CmdResult r = test::run("bake " + dir.path("quad.obj") + " --photons 1000 --quiet -o " +
                                                dir.path("b.vdb"), dir);
        EXPECT_EQ(r.code, 1) << r.err;
        EXPECT_EQ(r.err.rfind("vdb_bake: error: " + dir.path("cut.png") + ": texture of material 'tex': cannot read", 0), 0u)
            << "cut at " << cut << ": " << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "cut at " << cut << ": " << r.err;
        EXPECT_FALSE(test::fileExists(dir.path("b.vdb")));
    }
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

// ---- decoded in memory (issue #28): OIIO's lookups bit for bit, texel checks, the budget ---

// Writes @p values (rows top to bottom, @p nc channels) as an image of channel type @p type;
// @p window moves the data window inside a larger display window (an EXR's overscan/crop).
void writeImage(const std::string& path, int w, int h, int nc, OIIO::TypeDesc type,
                const std::vector<float>& values, bool window = false) {
    auto out = OIIO::ImageOutput::create(path);
    ASSERT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(w, h, nc, type);
    if (window) {
        spec.x = 3;
        spec.y = -2;
        spec.full_x = 0;
        spec.full_y = 0;
        spec.full_width = w + 5;
        spec.full_height = h + 1;
    }
    ASSERT_TRUE(out->open(path, spec)) << out->geterror();
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, values.data())) << out->geterror();
    out->close();
}

// The unit quad textured by @p file through the scene's textures, one material per wrap mode.
Scene wrapQuad(const std::string& file) {
    Scene s = texturedQuad(file, 1.f);
    for (TextureRef::Wrap w : {TextureRef::Wrap::Clamp, TextureRef::Wrap::Mirror}) {
        Material m = s.materials[0];
        m.albedoTexture.wrapS = m.albedoTexture.wrapT = w;
        m.name = "wrap" + std::to_string(int(w));
        s.materials.push_back(m);
    }
    openSceneTextures(s);
    return s;
}

// The textures are decoded into memory and looked up there; before, OIIO's TextureSystem looked
// them up (closest texel, no MIP levels, the material's wrap). Both must give the same bits for
// any (s, t), each channel type, odd and power-of-two sizes, grey images and a data window that
// is not the display window; and the mean must be the one OIIO's ImageCache pixels gave.
TEST(Texture, LookupsAreOiioTextureSystemsBitForBit) {
    TempDir dir;
    struct Img {
        const char* file;
        int w, h, nc;
        OIIO::TypeDesc type;
        bool window;
    } images[] = {{"u8.png", 5, 3, 3, OIIO::TypeDesc::UINT8, false},
                  {"u8a.png", 8, 4, 4, OIIO::TypeDesc::UINT8, false},
                  {"u16grey.png", 4, 4, 1, OIIO::TypeDesc::UINT16, false},
                  {"u16ga.png", 3, 7, 2, OIIO::TypeDesc::UINT16, false},
                  {"half.exr", 7, 2, 3, OIIO::TypeDesc::HALF, false},
                  {"float.exr", 16, 8, 4, OIIO::TypeDesc::FLOAT, false},
                  {"window.exr", 6, 5, 3, OIIO::TypeDesc::HALF, true},
                  {"u8.tif", 9, 9, 3, OIIO::TypeDesc::UINT8, false}};
    uint32_t seed = 12345;
    auto rnd = [&] {
        seed = seed * 1664525u + 1013904223u;
        return float(seed >> 8) / float(1u << 24);
    };
    for (const Img& img : images) {
        std::vector<float> values(size_t(img.w) * size_t(img.h) * size_t(img.nc));
        for (float& v : values) v = rnd();
        writeImage(dir.path(img.file), img.w, img.h, img.nc, img.type, values, img.window);
        const Scene s = wrapQuad(dir.path(img.file));

        // The reference: what texture.cpp did before (its TextureSystem set-up).
        OIIO::ImageCache* cache = OIIO::ImageCache::create(false);
        cache->attribute("max_memory_MB", 256.f);
        cache->attribute("autotile", 64);
        OIIO::TextureSystem* ts = OIIO::TextureSystem::create(false, cache);
        const OIIO::ustring name(dir.path(img.file));
        OIIO::TextureSystem::TextureHandle* handle = ts->get_texture_handle(name);
        OIIO::TextureSystem::Perthread* thread = ts->create_thread_info();
        OIIO::ImageSpec spec;
        ASSERT_TRUE(ts->get_imagespec(handle, nullptr, 0, spec));
        const bool srgb = img.type != OIIO::TypeDesc::HALF && img.type != OIIO::TypeDesc::FLOAT;
        const int nc = img.nc < 3 ? 1 : 3;
        const OIIO::TextureOpt::Wrap wraps[3] = {OIIO::TextureOpt::WrapPeriodic,
                                                 OIIO::TextureOpt::WrapClamp,
                                                 OIIO::TextureOpt::WrapMirror};
        // Coordinates: random in [-3, 4], exact texel edges and centres, and extremes.
        std::vector<float> coords;
        for (int i = 0; i < 400; ++i) coords.push_back(-3.f + 7.f * rnd());
        for (int n : {img.w, img.h, spec.full_width, spec.full_height})
            for (int k = -2 * n; k <= 3 * n; ++k) {
                coords.push_back(float(k) / float(n));
                coords.push_back((float(k) + 0.5f) / float(n));
            }
        for (float c : {0.f, -0.f, 1.f, 1e-30f, -1e-30f, 0.99999994f, 1.00000012f, 1e6f, -1e6f})
            coords.push_back(c);
        size_t compared = 0;
        for (uint32_t mat = 0; mat < 3; ++mat) {
            OIIO::TextureOpt opt;
            opt.swrap = opt.twrap = wraps[mat];
            opt.interpmode = OIIO::TextureOpt::InterpClosest;
            opt.mipmode = OIIO::TextureOpt::MipModeNoMIP;
            for (size_t a = 0; a < coords.size(); ++a) {
                const float sc = coords[a], tc = coords[(a * 7919 + 13) % coords.size()];
                OIIO::TextureOpt o = opt;
                float ref[3] = {0, 0, 0};
                ASSERT_TRUE(ts->texture(handle, thread, o, sc, tc, 0, 0, 0, 0, nc, ref));
                if (nc == 1) ref[1] = ref[2] = ref[0];
                if (srgb)
                    for (float& c : ref) c = srgbToLinear(c);
                const glm::vec3 got = s.textures->lookup(mat, sc, tc);
                for (int k = 0; k < 3; ++k)
                    ASSERT_EQ(std::memcmp(&got[k], &ref[k], sizeof(float)), 0)
                        << img.file << " wrap " << mat << " at (" << sc << ", " << tc << ") channel "
                        << k << ": " << got[k] << " vs OIIO's " << ref[k];
                ++compared;
            }
        }
        EXPECT_GT(compared, 3u * 400u);
        // The mean as texture.cpp computed it before: the cache's float pixels, row by row.
        std::vector<float> px(size_t(spec.width) * size_t(spec.height) * size_t(nc));
        ASSERT_TRUE(cache->get_pixels(name, 0, 0, spec.x, spec.x + spec.width, spec.y,
                                      spec.y + spec.height, 0, 1, 0, nc, OIIO::TypeDesc::FLOAT,
                                      px.data()));
        glm::dvec3 sum(0.0);
        for (size_t i = 0; i < size_t(spec.width) * size_t(spec.height); ++i)
            for (int k = 0; k < 3; ++k) {
                const float raw = px[i * size_t(nc) + size_t(std::min(k, nc - 1))];
                sum[k] += srgb ? srgbToLinear(raw) : raw;
            }
        const glm::vec3 mean(sum / (double(spec.width) * double(spec.height)));
        const glm::vec3 got = s.textures->mean(0);
        EXPECT_EQ(std::memcmp(&got, &mean, sizeof mean), 0) << img.file << ": mean " << got.x
                                                            << " vs " << mean.x;
        ts->destroy_thread_info(thread);
        OIIO::TextureSystem::destroy(ts);
        OIIO::ImageCache::destroy(cache);
    }
}

// A float image's texels above 1 would give an albedo above 1 (a material's is refused): every
// photon would bounce to the depth limit. Refused by message naming the file and the texel, as
// NaN, Inf and negative texels; the albedo factor times the texel is what must be in [0, 1].
TEST(Texture, FloatTexelsOutOfRangeAreRefusedByName) {
    TempDir dir;
    const float inf = std::numeric_limits<float>::infinity();
    auto quadError = [&](const std::string& file, float texel, float factor) {
        writeImage(dir.path(file), 2, 2, 3, OIIO::TypeDesc::FLOAT,
                   {0.5f, 0.5f, 0.5f, 0.2f, texel, 0.2f, 0.f, 0.f, 0.f, 1.f, 1.f, 1.f});
        dir.write("quad.mtl", "newmtl tex\nKd " + std::to_string(factor) + " " +
                                  std::to_string(factor) + " " + std::to_string(factor) +
                                  "\nmap_Kd " + file + "\n");
        std::string obj = "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
        obj += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
        return loadError(dir.write("quad.obj", obj));
    };
    std::string msg = quadError("two.exr", 2.f, 1.f);
    EXPECT_NE(msg.find(dir.path("two.exr") + ": texture of material 'tex': largest texel 2 (channel G) "
                       "times the material's albedo 1 is above 1"),
              std::string::npos)
        << msg;
    msg = quadError("huge.exr", 1e30f, 0.5f);
    EXPECT_NE(msg.find("huge.exr: texture of material 'tex': largest texel 1e+30 (channel G)"),
              std::string::npos)
        << msg;
    for (const auto& [file, v, text] :
         {std::tuple<const char*, float, const char*>{"nan.exr", std::nanf(""), "nan"},
          {"inf.exr", inf, "inf"},
          {"neg.exr", -0.25f, "-0.25"}}) {
        msg = quadError(file, v, 1.f);
        EXPECT_NE(msg.find(std::string(file) + ": texture of material 'tex': texel (1, 0) channel 1 is " +
                           text + "; texels must be finite and >= 0"),
                  std::string::npos)
            << msg;
    }
    // A texel of 2 under a factor of 0.5 is an albedo of 1: accepted, looked up as 2 x 0.5.
    EXPECT_EQ(quadError("ok.exr", 2.f, 0.5f), "(no error)");
    const Scene s = loadScene(dir.path("quad.obj"));
    EXPECT_EQ(albedoAt(s, 0.75f, 0.75f), glm::vec3(0.2f * 0.5f, 1.f, 0.2f * 0.5f));

    // The CLI: the same message, exit 1, no output.
    quadError("two.exr", 2.f, 1.f);
    const test::CmdResult r = test::run("bake " + dir.path("quad.obj") + " --photons 1000 -o " +
                                            dir.path("b.vdb"), dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("two.exr: texture of material 'tex': largest texel 2 (channel G)"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("b.vdb")));
}

// PNG's chunk CRC (ISO 3309 CRC-32).
uint32_t crc32(const std::string& bytes) {
    uint32_t c = 0xffffffffu;
    for (unsigned char b : bytes) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

// Writes a PNG of a w x h 8-bit RGB image whose pixel data (IDAT) holds its first row only: its
// header reads, its pixels cannot be decoded.
void writePngHeaderOnly(const std::string& path, uint32_t w, uint32_t h) {
    auto be32 = [](std::string& s, uint32_t v) {
        for (int k = 3; k >= 0; --k) s.push_back(char((v >> (8 * k)) & 0xff));
    };
    std::string ihdr = "IHDR";
    be32(ihdr, w);
    be32(ihdr, h);
    ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit, RGB, deflate, filter 0, no interlace
    std::string png = "\x89PNG\r\n\x1a\n";
    be32(png, 13);
    png += ihdr;
    be32(png, crc32(ihdr));
    // The first row (filter byte 0, black) as a zlib stream of one stored deflate block.
    const std::string row(1 + size_t(w) * 3, '\0');
    ASSERT_LT(row.size(), 65536u);
    std::string z = "\x78\x01\x01";
    const uint16_t len = uint16_t(row.size()), nlen = uint16_t(~len);
    z.append(reinterpret_cast<const char*>(&len), 2);  // little-endian, as deflate wants
    z.append(reinterpret_cast<const char*>(&nlen), 2);
    z += row;
    uint32_t a = 1, b = 0;  // Adler-32
    for (unsigned char c : row) {
        a = (a + c) % 65521u;
        b = (b + a) % 65521u;
    }
    be32(z, (b << 16) | a);
    const std::string idat = "IDAT" + z;
    be32(png, uint32_t(z.size()));
    png += idat;
    be32(png, crc32(idat));
    be32(png, 0);
    png += "IEND";
    be32(png, crc32("IEND"));
    std::ofstream(path, std::ios::binary) << png;
}

// --memory-limit is checked against the decoded size the image headers give before any pixel is
// decoded: an 8192^2 PNG with one row of pixels (192 MiB decoded) with a 200M limit is refused by the budget's
// message, not by the decoder's (which would fail on the missing pixels only after the check).
TEST(Texture, MemoryLimitIsCheckedFromTheHeadersBeforeDecoding) {
    TempDir dir;
    writePngHeaderOnly(dir.path("big.png"), 8192, 8192);
    const TextureHeader h = readTextureHeaders(texturedQuad(dir.path("big.png"), 1.f)).at(0);
    EXPECT_EQ(h.width, 8192);
    EXPECT_EQ(h.keptBytes(), 8192ull * 8192ull * 3ull);
    const std::string obj = writeQuadObj(dir, "big.png");
    const test::CmdResult r = test::run("bake " + obj + " --photons 1000 --memory-limit 200M -o " +
                                            dir.path("b.vdb"), dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("vdb_bake: error: --memory-limit: estimated peak memory "), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("decoding 1 texture " + dir.path("big.png") + ", 320 MiB"), std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("nothing was done"), std::string::npos) << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("b.vdb")));
    // Without the limit, the decoder reports the missing pixels (the header alone was not enough).
    const test::CmdResult r2 = test::run("bake " + obj + " --photons 1000 -o " + dir.path("b.vdb"), dir);
    EXPECT_EQ(r2.code, 1) << r2.err;
    EXPECT_NE(r2.err.find("big.png: texture of material 'tex': cannot read the pixels"), std::string::npos)
        << r2.err;
}

// The texture term of the estimate: each image as kept (RGB or grey, its channel type, 8-bit
// and 16-bit integer, half and float kept as they are) plus the reader's two scanline chunks of
// the largest image.
TEST(Texture, DecodeEstimateCountsTheKeptPixelsAndTheReadersChunks) {
    TextureHeader rgba8;
    rgba8.width = rgba8.height = 8192;
    rgba8.channels = 4;
    rgba8.keptChannels = 3;
    rgba8.keptChannelBytes = rgba8.fileChannelBytes = 1;
    TextureHeader greyHalf = rgba8;
    greyHalf.channels = greyHalf.keptChannels = 1;
    greyHalf.keptChannelBytes = greyHalf.fileChannelBytes = 2;
    const uint64_t row = 8192 * 4, chunk = (uint64_t(1) << 26) + row;
    EXPECT_EQ(textureDecodeBytes({}), 0u);
    EXPECT_EQ(textureDecodeBytes({rgba8}), 8192ull * 8192 * 3 + 2 * chunk);
    EXPECT_EQ(textureDecodeBytes({rgba8, greyHalf}), 8192ull * 8192 * 5 + 2 * chunk);
    TextureHeader small = rgba8;
    small.width = small.height = 16;
    EXPECT_EQ(textureDecodeBytes({small}), 16ull * 16 * 3 + 2 * 16 * 16 * 4);  // the whole file
    small.readsWhole = true;  // an interlaced PNG: decoded whole by the reader first
    EXPECT_EQ(textureDecodeBytes({small}), 16ull * 16 * 3 + 3 * 16 * 16 * 4);
}

// ---- glTF image URIs (issue #28) ------------------------------------------------------------

std::string base64(const std::string& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < in.size(); i += 3) {
        const auto b = [&](size_t j) { return j < in.size() ? uint32_t(static_cast<unsigned char>(in[j])) : 0u; };
        const uint32_t v = b(i) << 16 | b(i + 1) << 8 | b(i + 2);
        out += k[(v >> 18) & 63];
        out += k[(v >> 12) & 63];
        out += i + 1 < in.size() ? k[(v >> 6) & 63] : '=';
        out += i + 2 < in.size() ? k[v & 63] : '=';
    }
    return out;
}

// The quad of writeQuadGlb as a .gltf (geometry in a data URI buffer) whose baseColorTexture
// image has the URI @p uri.
std::string writeQuadGltf(const TempDir& dir, const std::string& uri) {
    const std::string bin = quadGeometry();
    const nlohmann::json j = quadGltfJson({{"index", 0}}, {{"uri", uri}},
                                          {{"byteLength", bin.size()},
                                           {"uri", "data:application/octet-stream;base64," + base64(bin)}});
    return dir.write("quad.gltf", j.dump());
}

// glTF URIs are RFC 3986: "%20" in a relative URI is a space (Assimp passed it on undecoded, and
// the file was missing); a '%' without two hex digits is refused naming the image.
TEST(Texture, GltfImageUrisArePercentDecoded) {
    TempDir dir;
    writeCornerPng(dir.path("my tex \xE2\x82\xAC.png"));
    const Scene s = loadScene(writeQuadGltf(dir, "my%20tex%20%E2%82%ac.png"));
    EXPECT_EQ(s.materials[0].albedoTexture.file, dir.path("my tex \xE2\x82\xAC.png"));
    expectCorners(s, "percent-encoded uri");
    const std::string p = writeQuadGltf(dir, "my%2tex.png");
    EXPECT_EQ(loadError(p), p + ": material 0 'tex': baseColorTexture images[0]: malformed URI "
                                "'my%2tex.png': a '%' not followed by two hex digits");
}

// Data URIs: base64 (Assimp decodes those itself), percent-encoded bytes without ";base64"
// (Assimp ignored them: "missing texture file ''"), and malformed ones refused by message naming
// the material and the image, from the library and the CLI.
TEST(Texture, GltfDataUrisDecodeOrAreRefusedByName) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const std::string png = readBytes(dir.path("corners.png"));
    const Scene b64 = loadScene(writeQuadGltf(dir, "data:image/png;base64," + base64(png)));
    EXPECT_TRUE(b64.materials[0].albedoTexture.embedded);
    expectCorners(b64, "base64 data uri");
    std::string pct = "data:image/png,";
    for (unsigned char c : png) {
        char buf[4];
        std::snprintf(buf, sizeof buf, "%%%02X", c);
        pct += buf;
    }
    const Scene percent = loadScene(writeQuadGltf(dir, pct));
    ASSERT_TRUE(percent.materials[0].albedoTexture.embedded);
    EXPECT_EQ(*percent.materials[0].albedoTexture.embedded, png);
    expectCorners(percent, "percent-encoded data uri");

    const std::string where = ": material 0 'tex': baseColorTexture images[0]: malformed data URI: ";
    const std::pair<std::string, std::string> bad[] = {
        {"data:image/png;base64" + base64(png), "no ',' before the data"},
        {"data:image/png;base64,iVBO*w==", "base64 data has a character '*' at offset 4 (only A-Z, "
                                           "a-z, 0-9, +, / and = padding)"},
        {"data:image/png;base64,iVBORw0", "base64 data of 7 characters is not a whole number of "
                                          "4-character groups"},
        {"data:image/png;base64,", "no data"},
        {"data:image/png,%8", "a '%' not followed by two hex digits"},
    };
    for (const auto& [uri, why] : bad) {
        const std::string p = writeQuadGltf(dir, uri);
        EXPECT_EQ(loadError(p), p + where + why) << uri;
    }
    const std::string p = writeQuadGltf(dir, bad[0].first);
    const test::CmdResult r = test::run("bake " + p + " --photons 1000 -o " + dir.path("b.vdb"), dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find("vdb_bake: error: " + p + where + bad[0].second), std::string::npos) << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("b.vdb")));
}


// ---- metallicRoughnessTexture ---------------------------------------------------------------

// The quad of writeQuadGltf with a baseColorTexture of @p baseUri (none when empty) and a
// metallicRoughnessTexture of @p mrUri (none when empty) reading UV set @p mrTexCoord; factors
// metallic 0.5, roughness 0.8. The mesh has TEXCOORD_0 and TEXCOORD_1 (the same UVs).
std::string writeMrQuadGltf(const TempDir& dir, const std::string& baseUri, const std::string& mrUri,
                            int mrTexCoord = 0) {
    const std::string bin = quadGeometry();
    nlohmann::json j = quadGltfJson({{"index", 0}}, {{"uri", baseUri.empty() ? mrUri : baseUri}},
                                    {{"byteLength", bin.size()},
                                     {"uri", "data:application/octet-stream;base64," + base64(bin)}});
    j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = 1;
    nlohmann::json& pbr = j["materials"][0]["pbrMetallicRoughness"];
    pbr["metallicFactor"] = 0.5;
    pbr["roughnessFactor"] = 0.8;
    if (baseUri.empty()) pbr.erase("baseColorTexture");
    if (!mrUri.empty()) {
        j["textures"].push_back({{"source", 1}});
        j["images"].push_back({{"uri", mrUri}});
        pbr["metallicRoughnessTexture"] = {{"index", 1}, {"texCoord", mrTexCoord}};
    }
    return dir.write("mr.gltf", j.dump());
}

// Embree's hit on the quad at (x, y, 0).
Hit quadHit(const Scene& s, float x, float y) {
    EmbreeScene rt(s);
    const Hit h = rt.intersect(glm::vec3(x, y, 1.f), glm::vec3(0.f, 0.f, -1.f));
    EXPECT_TRUE(h.valid());
    return h;
}

// glTF's metallicRoughnessTexture is linear data: roughness = factor x G, metallic = factor x B
// at each point (an 8-bit 128 is 128/255, not sRGB-decoded), while the same file as the base
// colour is sRGB-decoded (decoded once, the colour space by slot).
TEST(Texture, GltfMetallicRoughnessTextureIsLinearFactorTimesTexel) {
    TempDir dir;
    // 2x1: left texel (R, G, B) = (0, 128, 255), right (0, 64, 32); glTF UVs put the left texel
    // at x < 0.5.
    writePng(dir.path("mr.png"), 2, 1, {0, 128, 255, 0, 64, 32});
    const Scene s = loadScene(writeMrQuadGltf(dir, "mr.png", "mr.png"));
    const Material& m = s.materials[0];
    ASSERT_FALSE(m.metallicRoughnessTexture.empty());
    EXPECT_EQ(m.metallicRoughnessTexture.file, dir.path("mr.png"));
    EXPECT_TRUE(m.hasMetallicRoughnessMap());
    EXPECT_EQ(m.metallic, 0.5f);
    EXPECT_EQ(m.roughness, 0.8f);
    EXPECT_TRUE(s.importNotes.empty()) << s.importNotes[0];
    EXPECT_EQ(s.textures->decodedBytes(), 2u * 1u * 3u);  // one file, decoded once
    const struct {
        float x;
        int g, b;
    } cases[] = {{0.25f, 128, 255}, {0.75f, 64, 32}};
    for (const auto& c : cases) {
        const Hit h = quadHit(s, c.x, 0.5f);
        const glm::vec2 mr = surfaceMetallicRoughness(s, h.triangle, h.u, h.v);
        EXPECT_EQ(mr.x, 0.5f * (float(c.b) * (1.f / 255.f))) << c.x;
        EXPECT_EQ(mr.y, 0.8f * (float(c.g) * (1.f / 255.f))) << c.x;
        // The base colour of the same file is sRGB-decoded.
        EXPECT_EQ(surfaceAlbedo(s, h.triangle, h.u, h.v).y, srgbToLinear(float(c.g) * (1.f / 255.f)))
            << c.x;
    }
    // The BSDF follows the point: the two texels give different reflections.
    const glm::vec3 wo = glm::normalize(glm::vec3(0.3f, 0.1f, 0.9f));
    const glm::vec3 wi = glm::normalize(glm::vec3(-0.2f, 0.f, 0.95f));
    glm::vec3 f[2];
    for (int k = 0; k < 2; ++k) {
        const Hit h = quadHit(s, cases[k].x, 0.5f);
        const glm::vec2 mr = surfaceMetallicRoughness(s, h.triangle, h.u, h.v);
        f[k] = Bsdf(m, surfaceAlbedo(s, h.triangle, h.u, h.v), mr.x, mr.y).eval(wo, wi);
    }
    EXPECT_NE(f[0], f[1]);

    // Without a base-colour texture the map alone keeps the UVs and is read the same.
    const Scene alone = loadScene(writeMrQuadGltf(dir, "", "mr.png"));
    ASSERT_FALSE(alone.materials[0].isTextured());
    const Hit h = quadHit(alone, 0.75f, 0.5f);
    EXPECT_EQ(surfaceMetallicRoughness(alone, h.triangle, h.u, h.v),
              glm::vec2(0.5f * (32.f * (1.f / 255.f)), 0.8f * (64.f * (1.f / 255.f))));
}

// A material without the map: the factors, and the Bsdf the call sites build is today's.
TEST(Texture, WithoutAMetallicRoughnessTextureTheBsdfIsTodays) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    const Scene s = loadScene(writeMrQuadGltf(dir, "corners.png", ""));
    const Material& m = s.materials[0];
    ASSERT_TRUE(m.metallicRoughnessTexture.empty());
    ASSERT_FALSE(m.isLambert());
    for (float x : {0.25f, 0.75f}) {
        const Hit h = quadHit(s, x, 0.25f);
        const glm::vec2 mr = surfaceMetallicRoughness(s, h.triangle, h.u, h.v);
        EXPECT_EQ(mr, glm::vec2(m.metallic, m.roughness));
        const glm::vec3 a = surfaceAlbedo(s, h.triangle, h.u, h.v);
        const Bsdf today(m, a), perPoint(m, a, mr.x, mr.y);
        for (const glm::vec3& wi : {glm::vec3(0.f, 0.f, 1.f), glm::normalize(glm::vec3(0.5f, -0.3f, 0.6f)),
                                    glm::normalize(glm::vec3(-0.9f, 0.1f, 0.2f))}) {
            const glm::vec3 wo = glm::normalize(glm::vec3(0.2f, 0.4f, 0.8f));
            EXPECT_EQ(perPoint.eval(wo, wi), today.eval(wo, wi));
            EXPECT_EQ(perPoint.pdf(wo, wi), today.pdf(wo, wi));
        }
        EXPECT_EQ(perPoint.diffuseAlbedo(), today.diffuseAlbedo());
        EXPECT_EQ(perPoint.cacheReflectance(0.6f), today.cacheReflectance(0.6f));
    }
}

TEST(Texture, MetallicRoughnessTextureOutOfRangeOrOnAnotherUvSetIsRefused) {
    TempDir dir;
    // A float texel of 1.5 in G (roughness factor 0.8: 1.2).
    writeImage(dir.path("mr.exr"), 2, 1, 3, OIIO::TypeDesc::FLOAT, {0.f, 0.5f, 0.5f, 0.f, 1.5f, 0.25f});
    std::string p = writeMrQuadGltf(dir, "", "mr.exr");
    EXPECT_EQ(loadError(p), dir.path("mr.exr") +
                                ": metallicRoughnessTexture of material 'tex': texel (1, 0) channel G is 1.5, "
                                "which times the material's roughness factor 0.8 is above 1; roughness must "
                                "be in [0, 1] (scale the image, or lower the factor)");
    // Non-finite texels, as for the albedo.
    writeImage(dir.path("mr.exr"), 2, 1, 3, OIIO::TypeDesc::FLOAT,
               {0.f, 0.5f, 0.5f, 0.f, 0.5f, std::nanf("")});
    EXPECT_EQ(loadError(p), dir.path("mr.exr") +
                                ": metallicRoughnessTexture of material 'tex': texel (1, 0) channel 2 is nan; "
                                "texels must be finite and >= 0");
    // In range after the factor: read as it is (a float image is linear too).
    writeImage(dir.path("mr.exr"), 2, 1, 3, OIIO::TypeDesc::FLOAT, {0.f, 0.5f, 0.5f, 0.f, 1.25f, 2.f});
    const Scene ok = loadScene(p);
    const Hit h = quadHit(ok, 0.75f, 0.5f);
    EXPECT_EQ(surfaceMetallicRoughness(ok, h.triangle, h.u, h.v), glm::vec2(0.5f * 2.f, 0.8f * 1.25f));

    // The scene keeps one UV set per material.
    writePng(dir.path("mr.png"), 2, 1, {0, 128, 255, 0, 64, 32});
    p = writeMrQuadGltf(dir, "mr.png", "mr.png", 1);
    EXPECT_EQ(loadError(p), p + ": material 'tex': metallicRoughnessTexture reads texCoord 1 but "
                                "baseColorTexture reads texCoord 0; vdb_bake keeps one UV set per "
                                "material, so both must read the same");
    // A missing file is named with its key.
    p = writeMrQuadGltf(dir, "", "nowhere.png");
    EXPECT_EQ(loadError(p), p + ": material 'tex': metallicRoughnessTexture 'nowhere.png': missing texture file " +
                                dir.path("nowhere.png"));
}

TEST(Texture, ContentHashFollowsTheMetallicRoughnessPixels) {
    TempDir dir;
    writeCornerPng(dir.path("corners.png"));
    writePng(dir.path("mr.png"), 2, 1, {0, 128, 255, 0, 64, 32});
    const std::string p = writeMrQuadGltf(dir, "corners.png", "mr.png");
    const uint64_t h1 = loadScene(p).contentHash();
    EXPECT_EQ(loadScene(p).contentHash(), h1);
    writePng(dir.path("mr.png"), 2, 1, {0, 128, 255, 0, 64, 33});
    EXPECT_NE(loadScene(p).contentHash(), h1);
    // And without the map the scene hashes as before the map was read.
    const std::string plain = writeMrQuadGltf(dir, "corners.png", "");
    EXPECT_NE(loadScene(plain).contentHash(), h1);
}


// A JSON scene's override: metallic_roughness_texture, glTF's convention, on an OBJ with UVs.
TEST(Texture, JsonMetallicRoughnessTextureOverride) {
    TempDir dir;
    writeQuadObj(dir, "");
    writePng(dir.path("mr.png"), 2, 1, {0, 128, 255, 0, 64, 32});
    const Scene s = loadScene(dir.write("s.json", R"({"meshes": [{"file": "quad.obj", "material":
        {"metallic": 1, "roughness": 0.5, "metallic_roughness_texture": "mr.png"}}]})"));
    const Material& m = s.materials[s.triangleMaterial[0]];
    EXPECT_EQ(m.metallicRoughnessTexture.file, dir.path("mr.png"));
    const Hit h = quadHit(s, 0.25f, 0.5f);
    EXPECT_EQ(surfaceMetallicRoughness(s, h.triangle, h.u, h.v),
              glm::vec2(255.f * (1.f / 255.f), 0.5f * (128.f * (1.f / 255.f))));
    const std::string p = dir.write("bad.json", R"({"meshes": [{"file": "quad.obj", "material":
        {"metallic": 1, "metallic_roughness_texture": 3}}]})");
    EXPECT_EQ(loadError(p), p + ": meshes[0].material.metallic_roughness_texture: expected a string (an image "
                                "file) or null");
}

// ---- emission maps (glTF emissiveTexture, MTL map_Ke, JSON emission_texture) ---------------

// The quad's glTF with emissiveFactor @p factor x @p emissiveUri (no base-colour texture), the
// emissive texture on texCoord @p texCoord, and KHR_materials_emissive_strength @p strength.
std::string writeEmissiveQuadGltf(const TempDir& dir, const std::string& emissiveUri, float factor,
                                  float strength = 1.f, int texCoord = 0) {
    const std::string bin = quadGeometry();
    nlohmann::json j = quadGltfJson({{"index", 0}}, {{"uri", emissiveUri}},
                                    {{"byteLength", bin.size()},
                                     {"uri", "data:application/octet-stream;base64," + base64(bin)}});
    j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = 1;
    nlohmann::json& m = j["materials"][0];
    m["pbrMetallicRoughness"].erase("baseColorTexture");
    m["emissiveFactor"] = {factor, factor, factor};
    m["emissiveTexture"] = {{"index", 0}, {"texCoord", texCoord}};
    if (strength != 1.f) {
        m["extensions"] = {{"KHR_materials_emissive_strength", {{"emissiveStrength", strength}}}};
        j["extensionsUsed"] = {"KHR_materials_emissive_strength"};
    }
    return dir.write("emissive.gltf", j.dump());
}

// glTF's emissiveTexture is sRGB-encoded like a base colour: the emitted radiance at a point is
// emissiveFactor x strength x the decoded texel, and the importer no longer notes it as unread.
TEST(Texture, GltfEmissiveTextureIsFactorTimesTheSrgbDecodedTexel) {
    TempDir dir;
    writePng(dir.path("e.png"), 2, 1, {128, 128, 128, 255, 0, 64});
    const Scene s = loadScene(writeEmissiveQuadGltf(dir, "e.png", 0.5f, 8.f));
    const Material& m = s.materials[s.triangleMaterial[0]];
    ASSERT_TRUE(m.hasEmissionMap());
    EXPECT_EQ(m.emission, glm::vec3(4.f));
    for (const std::string& note : s.importNotes) EXPECT_EQ(note.find("emissiveTexture"), std::string::npos) << note;
    const Hit left = quadHit(s, 0.25f, 0.5f), right = quadHit(s, 0.75f, 0.5f);
    EXPECT_EQ(surfaceEmission(s, left.triangle, left.u, left.v), glm::vec3(4.f * srgbToLinear(128.f / 255.f)));
    EXPECT_EQ(surfaceEmission(s, right.triangle, right.u, right.v),
              4.f * glm::vec3(1.f, 0.f, srgbToLinear(64.f / 255.f)));
    // The albedo is untouched by the emission map.
    EXPECT_EQ(surfaceAlbedo(s, left.triangle, left.u, left.v), m.albedo);
    // With emissiveFactor 0 the map emits nothing: not decoded, and said so.
    const Scene dark = loadScene(writeEmissiveQuadGltf(dir, "e.png", 0.f));
    EXPECT_FALSE(dark.materials[0].hasEmissionMap());
    EXPECT_TRUE(readTextureHeaders(dark).empty());
    bool noted = false;
    for (const std::string& note : dark.importNotes)
        noted = noted || note.find("its emissiveTexture is not read: the emission factor (emissiveFactor) is 0") !=
                             std::string::npos;
    EXPECT_TRUE(noted);
    // The hash follows the map's pixels.
    const std::string p = writeEmissiveQuadGltf(dir, "e.png", 0.5f);
    const uint64_t h1 = loadScene(p).contentHash();
    writePng(dir.path("e.png"), 2, 1, {128, 128, 128, 255, 0, 65});
    EXPECT_NE(loadScene(p).contentHash(), h1);
}

TEST(Texture, EmissionMapErrorsAreNamed) {
    TempDir dir;
    writePng(dir.path("e.png"), 2, 1, {128, 128, 128, 255, 0, 64});
    // One UV set per material: an emissive map on another than the base colour's is refused.
    {
        const std::string bin = quadGeometry();
        nlohmann::json j = quadGltfJson({{"index", 0}}, {{"uri", "e.png"}},
                                        {{"byteLength", bin.size()},
                                         {"uri", "data:application/octet-stream;base64," + base64(bin)}});
        j["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = 1;
        j["materials"][0]["emissiveFactor"] = {1, 1, 1};
        j["materials"][0]["emissiveTexture"] = {{"index", 0}, {"texCoord", 1}};
        const std::string p = dir.write("two_sets.gltf", j.dump());
        EXPECT_EQ(loadError(p), p + ": material 'tex': emissiveTexture reads texCoord 1 but baseColorTexture reads "
                                    "texCoord 0; vdb_bake keeps one UV set per material, so both must read the same");
    }
    // A missing file.
    {
        const std::string p = writeEmissiveQuadGltf(dir, "gone.png", 1.f);
        EXPECT_NE(loadError(p).find("missing texture file " + dir.path("gone.png")), std::string::npos)
            << loadError(p);
    }
    // A float texel x the factor beyond the emission range.
    {
        writeImage(dir.path("hot.exr"), 1, 1, 3, OIIO::TypeDesc::FLOAT, {1e20f, 1.f, 1.f});
        const std::string p = writeEmissiveQuadGltf(dir, "hot.exr", 1e12f);
        EXPECT_EQ(loadError(p), dir.path("hot.exr") + ": emission texture of material 'tex': largest texel 1e+20 "
                                                      "(channel R) times the material's emission 1e+12 is above "
                                                      "1e+30 W/(sr m^2) (scale the image, or lower the emission factor)");
    }
    // The JSON override's type.
    {
        writeQuadObj(dir, "");
        const std::string p = dir.write("bad.json", R"({"meshes": [{"file": "quad.obj", "material":
            {"emission": [1, 1, 1], "emission_texture": 3}}]})");
        EXPECT_EQ(loadError(p), p + ": meshes[0].material.emission_texture: expected a string (an image file) or "
                                    "null");
    }
}

// MTL's map_Ke, and the JSON scene's emission_texture on an OBJ with UVs.
TEST(Texture, MtlMapKeAndTheJsonEmissionTexture) {
    TempDir dir;
    writePng(dir.path("e.png"), 2, 1, {255, 255, 255, 0, 0, 0});
    dir.write("quad.mtl", "newmtl tex\nKd 0 0 0\nKe 3 3 3\nmap_Ke e.png\n");
    const std::string obj = dir.write("quad.obj",
                                      "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\n"
                                      "vt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
    const Scene s = loadScene(obj);
    ASSERT_TRUE(s.materials[s.triangleMaterial[0]].hasEmissionMap());
    Hit h = quadHit(s, 0.25f, 0.5f);
    EXPECT_EQ(surfaceEmission(s, h.triangle, h.u, h.v), glm::vec3(3.f));
    h = quadHit(s, 0.75f, 0.5f);
    EXPECT_EQ(surfaceEmission(s, h.triangle, h.u, h.v), glm::vec3(0.f));
    // map_Ke options are refused as map_Kd's are.
    dir.write("quad.mtl", "newmtl tex\nKe 3 3 3\nmap_Ke -s 2 2 1 e.png\n");
    EXPECT_EQ(loadError(obj), dir.path("quad.mtl") + ":3: map_Ke option '-s' is not supported (vdb_bake reads "
                                                     "-clamp, -blendu and -blendv); put a scale or offset into the "
                                                     "mesh's texture coordinates");
    dir.write("quad.mtl", "newmtl tex\nKe 0 0 0\n");
    const Scene j = loadScene(dir.write("s.json", R"({"meshes": [{"file": "quad.obj", "material":
        {"emission": [2, 2, 2], "emission_texture": "e.png"}}]})"));
    h = quadHit(j, 0.25f, 0.5f);
    EXPECT_EQ(surfaceEmission(j, h.triangle, h.u, h.v), glm::vec3(2.f));
    h = quadHit(j, 0.75f, 0.5f);
    EXPECT_EQ(surfaceEmission(j, h.triangle, h.u, h.v), glm::vec3(0.f));
}

// Irradiance on a plane parallel to a Lambertian rectangle [x0, x1] x [y0, y1] of radiance L at
// height h, at the plane's point (x, y): pi L times the form factor, the sum of four signed
// corner rectangles' (Howell's catalogue, C-11: a differential area below a corner).
double rectangleIrradiance(double L, double h, double x0, double x1, double y0, double y1, double x, double y) {
    const auto corner = [&](double a, double b) {
        const double A = std::abs(a) / h, B = std::abs(b) / h;
        const double sA = std::sqrt(1.0 + A * A), sB = std::sqrt(1.0 + B * B);
        const double F = (A / sA * std::atan(B / sA) + B / sB * std::atan(A / sB)) / (2.0 * kPi);
        return (a < 0) != (b < 0) ? -F : F;
    };
    const double F = corner(x1 - x, y1 - y) - corner(x0 - x, y1 - y) - corner(x1 - x, y0 - y) + corner(x0 - x, y0 - y);
    return kPi * L * F;
}

// A ceiling emitter z = 1 over [0, 1]^2 facing down, its emission map white on the left half and
// black on the right, above a floor of albedo 0.5; the reference: the left half alone emitting
// (untextured), the right half black. Both emitters have albedo 0.
Scene halfLitCeiling(const std::string& png, bool textured) {
    Scene s;
    s.materials.push_back(Material{"floor", glm::vec3(0.5f), glm::vec3(0.f)});
    test::addQuad(s, {-1, -1, 0}, {2, -1, 0}, {2, 2, 0}, {-1, 2, 0}, 0);  // faces +z
    const float nan = std::nanf("");
    const std::array<glm::vec2, 3> none{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
    s.triangleUV = {none, none};
    const glm::vec3 L(2.f);
    if (textured) {
        Material e{"emitter", glm::vec3(0.f), L};
        e.emissionTexture = textureFile(png, "test: ");
        s.materials.push_back(e);
        test::addQuad(s, {0, 0, 1}, {0, 1, 1}, {1, 1, 1}, {1, 0, 1}, 1);  // faces -z, UV = xy
        s.triangleUV.push_back({glm::vec2(0, 0), glm::vec2(0, 1), glm::vec2(1, 1)});
        s.triangleUV.push_back({glm::vec2(0, 0), glm::vec2(1, 1), glm::vec2(1, 0)});
    } else {
        s.materials.push_back(Material{"lit half", glm::vec3(0.f), L});
        s.materials.push_back(Material{"dark half", glm::vec3(0.f), glm::vec3(0.f)});
        test::addQuad(s, {0, 0, 1}, {0, 1, 1}, {0.5f, 1, 1}, {0.5f, 0, 1}, 1);
        test::addQuad(s, {0.5f, 0, 1}, {0.5f, 1, 1}, {1, 1, 1}, {1, 0, 1}, 2);
        s.triangleUV.clear();
    }
    s.sourcePath = textured ? "textured ceiling" : "half ceiling";
    openSceneTextures(s);
    return s;
}

// Photons leave the emitter with the emission at their own point: the emitted power is the
// map's (the white half's, pi L A / 2), none from the black half, however the light's mean was
// estimated; the floor receives the same power, left and right, as under the half emitter.
TEST(Texture, AnEmissionMapEmitsPhotonsAsItsTexels) {
    TempDir dir;
    writePng(dir.path("half.png"), 2, 1, {255, 255, 255, 0, 0, 0});
    const Scene s = halfLitCeiling(dir.path("half.png"), true);
    const Scene ref = halfLitCeiling("", false);
    const LightSet lights(s);
    ASSERT_EQ(lights.lights().size(), 2u);  // both triangles are part white
    Rng rng(3, 0);
    glm::dvec3 total(0.0), onBlack(0.0);
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const LightSet::Emission e = lights.emit(rng);
        total += glm::dvec3(e.power);
        if (e.origin.x > 0.5f) onBlack += glm::dvec3(e.power);
    }
    // The white half: pi L A = pi x 2 x 0.5 W. A photon carries 0 or pi L A_tri / P(tri), so
    // the mean is within 1 % (sigma 0.22 %: the photon powers' spread is their mean).
    const double expected = kPi * 2.0 * 0.5;
    EXPECT_NEAR(total.x / n, expected, 0.01 * expected);
    EXPECT_EQ(onBlack, glm::dvec3(0.0));
    // A map black on a whole triangle makes it no light.
    writePng(dir.path("diag.png"), 1, 1, {0, 0, 0});
    Scene black = halfLitCeiling(dir.path("diag.png"), true);
    black.pointLights.push_back({glm::vec3(0.5f, 0.5f, 0.5f), glm::vec3(1.f)});
    EXPECT_EQ(LightSet(black).lights().size(), 1u);
    EXPECT_THROW(LightSet(halfLitCeiling(dir.path("diag.png"), true)), InputError);

    // The floor's power (E x area over its clusters) left and right of x = 0.5.
    auto floorPower = [&](const Scene& sc) {
        OctreeCache cache = bake(sc, 16, 400000);
        glm::dvec2 sum(0.0);
        for (auto it = cache.indexGrid().tree().cbeginValueOn(); it; ++it) {
            const openvdb::Vec3d w = cache.transform().indexToWorld(it.getCoord());
            if (w.z() > 0.5) continue;
            for (int32_t i = it.getValue(); i != OctreeCache::kNoCluster; i = cache.clusters()[size_t(i)].next) {
                const Cluster& cl = cache.clusters()[size_t(i)];
                for (int side = 0; side < 2; ++side)
                    (w.x() < 0.5 ? sum.x : sum.y) += double(cl.irradiance[side].x()) * cl.area;
            }
        }
        return sum;
    };
    const glm::dvec2 a = floorPower(s), b = floorPower(ref);
    std::printf("floor power left/right: emission map %.5f %.5f, half emitter %.5f %.5f\n", a.x, a.y, b.x, b.y);
    // Noise: ~1e5 photons land on each side (0.3 % each); the map's zero-power photons double it.
    EXPECT_NEAR(a.x, b.x, 0.02 * b.x);
    EXPECT_NEAR(a.y, b.y, 0.02 * b.y);
}

// The renderer's light samples take the emission at their point: gather-mode radiance of the
// floor (no indirect light: the emitter's albedo is 0) is albedo / pi x the rectangle's analytic
// irradiance, the white half's; and the emitter seen by the camera shows its map.
TEST(Texture, AnEmissionMapLightsTheFloorAsTheWhiteHalfAlone) {
    TempDir dir;
    writePng(dir.path("half.png"), 2, 1, {255, 255, 255, 0, 0, 0});
    const Scene s = halfLitCeiling(dir.path("half.png"), true);
    const OctreeCache cache = bake(s, 16, 20000);
    EmbreeScene rt(s);
    LightSet lights(s);
    Camera cam;  // below the ceiling, looking down at the floor under it
    cam.eye = glm::vec3(0.5f, -0.6f, 0.8f);
    cam.target = glm::vec3(0.5f, 0.5f, 0.f);
    cam.fovDegrees = 50.f;
    const int n = 32;
    PinholeCamera camera(cam, n, n);
    RenderOptions o;
    o.mode = RenderMode::Gather;
    o.width = o.height = n;
    o.spp = o.shadeSpp = 64;
    o.lightSamples = 4;
    o.gatherRays = 1;
    const Image img = renderImage(rt, lights, &cache, camera, o);
    // 4x4-pixel blocks: 16 x 64 x 4 light samples, half of them on black (relative sigma ~1.6 %);
    // tolerance 6 %, pixels compared with the analytic value at their centre (the irradiance
    // varies over a unit distance; a pixel spans ~0.05).
    int checked = 0;
    for (int by = 0; by < n; by += 4)
        for (int bx = 0; bx < n; bx += 4) {
            double got = 0.0, want = 0.0;
            bool floor = true;
            for (int y = by; y < by + 4; ++y)
                for (int x = bx; x < bx + 4; ++x) {
                    const glm::vec3 d = camera.direction(float(x) + 0.5f, float(y) + 0.5f);
                    if (d.z >= -1e-3f) {
                        floor = false;
                        continue;
                    }
                    const glm::vec3 p = cam.eye + (cam.eye.z / -d.z) * d;
                    if (p.x < -0.9f || p.x > 1.9f || p.y < -0.9f || p.y > 1.9f) floor = false;
                    got += img.rgb[(size_t(y) * n + size_t(x)) * 3];
                    want += 0.5 / kPi * rectangleIrradiance(2.0, 1.0, 0.0, 0.5, 0.0, 1.0, p.x, p.y);
                }
            if (!floor) continue;
            EXPECT_NEAR(got, want, 0.06 * want) << "block " << bx << "," << by;
            ++checked;
        }
    EXPECT_GT(checked, 20);
    // Seen from below, the emitter shows its map: L on the white half, 0 on the black.
    Camera up;
    up.eye = glm::vec3(0.5f, 0.5f, 0.4f);
    up.target = glm::vec3(0.5f, 0.5f, 1.f);
    up.up = glm::vec3(0.f, 1.f, 0.f);
    up.fovDegrees = 60.f;
    PinholeCamera upCamera(up, n, n);
    RenderOptions d;
    d.mode = RenderMode::Direct;
    d.width = d.height = n;
    d.spp = 16;
    const Image seen = renderImage(rt, lights, &cache, upCamera, d);
    int lit = 0, dark = 0;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            const glm::vec3 ray = upCamera.direction(float(x) + 0.5f, float(y) + 0.5f);
            const glm::vec3 p = up.eye + ((1.f - up.eye.z) / ray.z) * ray;
            if (p.x < 0.05f || p.x > 0.95f || p.y < 0.05f || p.y > 0.95f || std::abs(p.x - 0.5f) < 0.05f) continue;
            const float want = p.x < 0.5f ? 2.f : 0.f;
            EXPECT_NEAR(seen.rgb[(size_t(y) * n + size_t(x)) * 3], want, 1e-5f) << "pixel " << x << "," << y;
            (p.x < 0.5f ? lit : dark)++;
        }
    EXPECT_GT(lit, 50);
    EXPECT_GT(dark, 50);
}


}  // namespace
}  // namespace vdb_bake
