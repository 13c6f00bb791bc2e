#include "vdb_bake/scene/import.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

std::string loadError(const std::string& path) {
    try {
        loadScene(path);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << "loadScene(" << path << ") did not throw InputError";
    return "";
}

const char* kTriObj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

// A legal glTF with a node but no mesh (Blender's exporter on a scene of lights only) said
// "file is incomplete or malformed" (Assimp's flag); issue #28's sweep.
TEST(Import, AGltfWithoutMeshesSaysItHasNoTriangles) {
    test::TempDir dir;
    const std::string p = dir.write(
        "empty.gltf", R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
                          "nodes": [{"name": "Empty"}]})");
    EXPECT_EQ(loadError(p), p + ": scene has no triangles (the glTF holds no meshes)");
    // A malformed file keeps its own message.
    const std::string bad = dir.write("bad.obj", "v 0 0 0\nf 1 2 9\n");
    EXPECT_NE(loadError(bad).find(bad + ": "), std::string::npos) << loadError(bad);
}

TEST(Import, ObjWithMtlMaterials) {
    test::TempDir dir;
    dir.write("m.mtl", "newmtl wall\nKd 0.5 0.25 0.125\nnewmtl lamp\nKd 0.1 0.1 0.1\nKe 10 20 30\n");
    std::string p = dir.write("s.obj",
                              "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
                              "usemtl wall\nf 1 2 3\nusemtl lamp\nf 2 4 3\n");
    Scene s = loadScene(p);
    ASSERT_EQ(s.triangleCount(), 2u);
    const Material& wall = s.materials[s.triangleMaterial[0]];
    const Material& lamp = s.materials[s.triangleMaterial[1]];
    EXPECT_EQ(wall.albedo, glm::vec3(0.5f, 0.25f, 0.125f));
    EXPECT_FALSE(wall.isEmissive());
    EXPECT_EQ(lamp.emission, glm::vec3(10, 20, 30));
    // Winding is kept: counter-clockwise seen from +z => normal +z.
    EXPECT_GT(s.geometricNormal(0).z, 0.0);
    EXPECT_GT(s.geometricNormal(1).z, 0.0);
}

// What Assimp 5.2 would do silently with an OBJ's materials is refused by name (a missing
// .mtl, an undefined usemtl, a map_Kd option it drops) or said in a note (its fallback .mtl, a
// usemtl in a file with no .mtl at all).
TEST(ImportErrors, ObjMaterialsAssimpWouldDropSilently) {
    test::TempDir dir;
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    const std::string missing = dir.write("a.obj", "mtllib gone.mtl\n" + tri + "usemtl red\nf 1 2 3\n");
    EXPECT_EQ(loadError(missing), missing + ":1: mtllib 'gone.mtl': no such file (nor " + dir.path("a.mtl") +
                                      ", Assimp's fallback); its materials would all be grey");
    // The fallback: the .obj's own name with .mtl.
    dir.write("a.mtl", "newmtl red\nKd 0.5 0 0\n");
    const Scene fb = loadScene(missing);
    EXPECT_EQ(fb.materials[fb.triangleMaterial[0]].albedo, glm::vec3(0.5f, 0.f, 0.f));
    ASSERT_EQ(fb.importNotes.size(), 1u);
    EXPECT_EQ(fb.importNotes[0], missing + ":1: mtllib 'gone.mtl': no such file; read " + dir.path("a.mtl") +
                                     " instead (Assimp's fallback)");
    // A usemtl the .mtl does not define (Assimp makes it grey).
    dir.write("m.mtl", "newmtl wall\nKd 0.5 0.5 0.5\n");
    const std::string typo = dir.write("t.obj", "mtllib m.mtl\n" + tri + "usemtl wal\nf 1 2 3\n");
    EXPECT_EQ(loadError(typo), typo + ":5: usemtl 'wal': no material of that name in " + dir.path("m.mtl"));
    // Without any .mtl the faces are grey, and a note says so.
    const std::string bare = dir.write("b.obj", tri + "usemtl wall\nf 1 2 3\n");
    const Scene b = loadScene(bare);
    ASSERT_EQ(b.importNotes.size(), 1u);
    EXPECT_EQ(b.importNotes[0], bare + ":4: usemtl 'wall': the file names no .mtl, so its faces get the "
                                       "default grey material");
    // map_Kd options: -clamp (and -blendu/-blendv) are read; a scale, offset or tone option is not.
    dir.write("s.mtl", "newmtl tex\nKd 1 1 1\nmap_Kd -clamp on -s 2 2 1 tex.png\n");
    const std::string scaled = dir.write("s.obj", "mtllib s.mtl\n" + tri + "usemtl tex\nf 1 2 3\n");
    EXPECT_EQ(loadError(scaled), dir.path("s.mtl") + ":3: map_Kd option '-s' is not supported (vdb_bake "
                                 "reads -clamp, -blendu and -blendv); put a scale or offset into the "
                                 "mesh's texture coordinates");
    dir.write("s.mtl", "newmtl tex\nKd 1 1 1\n  MAP_KD -mm 0 2 tex.png\n");
    EXPECT_EQ(loadError(scaled), dir.path("s.mtl") + ":3: map_Kd option '-mm' is not supported (vdb_bake "
                                 "reads -clamp, -blendu and -blendv); put a scale or offset into the "
                                 "mesh's texture coordinates");
}

TEST(Import, AsciiPly) {
    test::TempDir dir;
    std::string p = dir.write("s.ply",
                              "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                              "property float y\nproperty float z\nelement face 1\n"
                              "property list uchar int vertex_indices\nend_header\n"
                              "0 0 0\n2 0 0\n2 2 0\n0 2 0\n4 0 1 2 3\n");
    Scene s = loadScene(p);
    EXPECT_EQ(s.triangleCount(), 2u);  // the quad is triangulated
    Bounds b = s.bounds();
    EXPECT_EQ(b.hi, glm::dvec3(2, 2, 0));
}

std::string base64(const void* data, size_t n) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    auto* b = static_cast<const unsigned char*>(data);
    std::string out;
    for (size_t i = 0; i < n; i += 3) {
        unsigned v = b[i] << 16 | (i + 1 < n ? b[i + 1] << 8 : 0) | (i + 2 < n ? b[i + 2] : 0);
        out += k[(v >> 18) & 63];
        out += k[(v >> 12) & 63];
        out += i + 1 < n ? k[(v >> 6) & 63] : '=';
        out += i + 2 < n ? k[v & 63] : '=';
    }
    return out;
}

// A one-triangle glTF whose materials are @p materials (a JSON array): the triangle has the
// first; the others are read all the same. @p extra: more top-level keys, each followed by a
// comma; @p node: the mesh's node.
std::string oneTriangleGltf(const std::string& materials, const std::string& extra = "",
                            const std::string& node = R"({"mesh": 0})") {
    const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    return R"({
      "asset": {"version": "2.0"},
      "scene": 0, "scenes": [{"nodes": [0]}],
      "nodes": [)" + node + R"(],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
      "materials": )" + materials + R"(,)" + extra + R"(
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                     "min": [0, 0, 0], "max": [1, 1, 0]}],
      "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
      "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,)" +
           base64(pos, sizeof pos) + R"("}]
    })";
}

TEST(Import, GltfBaseColorAndEmissiveStrength) {
    test::TempDir dir;
    const std::string gltf = oneTriangleGltf(R"([{"name": "glow",
        "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0]},
        "emissiveFactor": [1.0, 0.5, 0.25],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}}}])",
        R"("extensionsUsed": ["KHR_materials_emissive_strength"],)",
        R"({"mesh": 0, "translation": [0, 0, 5]})");
    Scene s = loadScene(dir.write("s.gltf", gltf));
    ASSERT_EQ(s.triangleCount(), 1u);
    const Material& m = s.materials[s.triangleMaterial[0]];
    EXPECT_NEAR(m.albedo.x, 0.2f, 1e-6f);
    EXPECT_NEAR(m.albedo.z, 0.6f, 1e-6f);
    EXPECT_NEAR(m.emission.x, 4.0f, 1e-6f);
    EXPECT_NEAR(m.emission.z, 1.0f, 1e-6f);
    EXPECT_FLOAT_EQ(s.vertex(0, 0).z, 5.f);  // node transform applied
}

// A glTF index past the vertices of its mesh: Assimp drops that triangle and only logs it
// (issue #28's sweep: "2 triangles", exit 0); OBJ and PLY refuse such a face, so does a glTF.
// In range (index 3 of 4 vertices) the same file loads.
TEST(ImportErrors, GltfIndexPastTheVerticesIsRefused) {
    test::TempDir dir;
    auto gltf = [](uint16_t last) {
        const float pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
        const uint16_t idx[6] = {0, 1, 2, 1, 3, last};
        std::string bin(reinterpret_cast<const char*>(pos), sizeof pos);
        bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
        return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
          "nodes": [{"mesh": 0}],
          "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
          "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                         "min": [0, 0, 0], "max": [1, 1, 0]},
                        {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}],
          "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                          {"buffer": 0, "byteOffset": 48, "byteLength": 12}],
          "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,)" +
               base64(bin.data(), bin.size()) + R"("}]})";
    };
    EXPECT_EQ(loadScene(dir.write("ok.gltf", gltf(2))).triangleCount(), 2u);
    const std::string p = dir.write("oob.gltf", gltf(60000));
    EXPECT_EQ(loadError(p), p + ": a triangle's index is past the vertices of its mesh (Assimp: "
                                "Some faces had out-of-range indices. Those faces were dropped.)");
}

// emissiveFactor x emissiveStrength beyond the radiance limit, and beyond float (inf).
TEST(ImportErrors, GltfEmissionBeyondTheLimit) {
    test::TempDir dir;
    for (const char* strength : {"1e31", "1e38"}) {
        const std::string gltf = oneTriangleGltf(
            std::string(R"([{"name": "sun", "emissiveFactor": [1.0, 100.0, 1.0],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": )") +
                strength + "}}}]",
            R"("extensionsUsed": ["KHR_materials_emissive_strength"],)");
        const std::string p = dir.write("s.gltf", gltf);
        EXPECT_EQ(loadError(p), p + ": material 'sun': emission " +
                                    (std::string(strength) == "1e31" ? "1e+31" : "1e+38") +
                                    " is not a radiance in [0, 1e+30] W/(sr m^2)")
            << strength;
    }
}

TEST(Import, JsonSceneTransformsOverridesLightsCameras) {
    test::TempDir dir;
    dir.write("m.mtl", "newmtl a\nKd 0.5 0.5 0.5\n");
    dir.write("t.obj", std::string("mtllib m.mtl\nusemtl a\n") + kTriObj);
    std::string p = dir.write("s.json", R"({
      "meters_per_unit": 0.01,
      "meshes": [
        {"file": "t.obj", "transform": {"translate": [10, 0, 0], "scale": 2}},
        {"file": "t.obj", "materials": {"a": {"albedo": [0.1, 0.2, 0.3], "emission": 5}}}
      ],
      "point_lights": [{"position": [0, 3, 0], "power": [100, 50, 25]}],
      "cameras": [{"name": "front", "eye": [0, 0, 10], "target": [0, 0, 0], "fov": 30}]
    })");
    Scene s = loadScene(p);
    ASSERT_EQ(s.triangleCount(), 2u);
    EXPECT_EQ(s.vertex(0, 1), glm::vec3(12, 0, 0));  // (1,0,0) scaled by 2 then moved by 10
    EXPECT_EQ(s.materials[s.triangleMaterial[0]].albedo, glm::vec3(0.5f));
    EXPECT_EQ(s.materials[s.triangleMaterial[1]].albedo, glm::vec3(0.1f, 0.2f, 0.3f));
    EXPECT_EQ(s.materials[s.triangleMaterial[1]].emission, glm::vec3(5.f));
    ASSERT_EQ(s.pointLights.size(), 1u);
    EXPECT_EQ(s.pointLights[0].power, glm::vec3(100, 50, 25));
    ASSERT_NE(s.findCamera("front"), nullptr);
    EXPECT_EQ(s.findCamera("front")->fovDegrees, 30.f);
    EXPECT_DOUBLE_EQ(s.metersPerUnit, 0.01);
}

TEST(Import, CornellBoxIsTheMeasuredBox) {
    Scene s = loadScene(test::cornellScenePath());
    EXPECT_EQ(s.triangleCount(), 32u);  // 6 quads + 2 blocks of 5 quads, as triangles
    Bounds b = s.bounds();
    EXPECT_DOUBLE_EQ(b.hi.x, 556.0);
    EXPECT_DOUBLE_EQ(b.hi.y, 548.8f);
    EXPECT_DOUBLE_EQ(b.hi.z, 559.2f);
    int emissive = 0;
    for (size_t t = 0; t < s.triangleCount(); ++t)
        if (s.materials[s.triangleMaterial[t]].isEmissive()) {
            ++emissive;
            EXPECT_LT(s.geometricNormal(t).y, 0.0) << "the light must face down";
        }
    EXPECT_EQ(emissive, 2);
    ASSERT_NE(s.findCamera("main"), nullptr);
}

TEST(ImportErrors, MissingFile) {
    EXPECT_EQ(loadError("/no/such/scene.obj"), "/no/such/scene.obj: no such file");
}

TEST(ImportErrors, UnsupportedFormat) {
    test::TempDir dir;
    std::string p = dir.write("s.stl", "solid x\nendsolid x\n");
    EXPECT_EQ(loadError(p), p + ": unsupported format '.stl' (supported: .obj, .ply, .gltf, .glb, .json)");
}

TEST(ImportErrors, EmptyFile) {
    test::TempDir dir;
    std::string p = dir.write("s.obj", "");
    EXPECT_EQ(loadError(p), p + ": file is empty");
}

TEST(ImportErrors, MalformedObj) {
    test::TempDir dir;
    std::string garbage = dir.write("g.obj", "this is\nnot an obj\nf a b c\n");
    EXPECT_NE(loadError(garbage).find("g.obj: cannot import: "), std::string::npos);
    std::string badIndex = dir.write("i.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    EXPECT_EQ(loadError(badIndex), badIndex + ": cannot import: OBJ: vertex index out of range");
}

// Fuzzing regression (mesh_import, session 6): the corpus triangle .glb with its JSON chunk's
// length set to 0x6503031c (1.7 GB) made Assimp allocate 2 GB and take 8 s. A binary glTF's header
// and chunk lengths are now checked against the file before Assimp reads it.
TEST(ImportErrors, FuzzFoundGlbChunkLongerThanTheFile) {
    test::TempDir dir;
    std::ifstream in(test::sourceDir() + "/tests/fuzz/corpus/mesh_import/tri.glb", std::ios::binary);
    std::string glb((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    glb.erase(0, 1);  // the fuzz target's format-selector byte
    const std::string ok = dir.write("ok.glb", glb);
    EXPECT_EQ(loadScene(ok).triangles.size(), 1u);
    auto patched = [&](const char* name, size_t at, uint32_t value) {
        std::string b = glb;
        std::memcpy(b.data() + at, &value, 4);
        return dir.write(name, b);
    };
    const std::string huge = patched("huge.glb", 12, 0x6503031cu);
    EXPECT_EQ(loadError(huge), huge + ": malformed glb: chunk 0 says 1694696220 bytes, " +
                                   std::to_string(glb.size() - 20) + " are left in the file");
    const std::string len = patched("len.glb", 8, 12);
    EXPECT_EQ(loadError(len), len + ": malformed glb: the header says 12 bytes, the file has " +
                                  std::to_string(glb.size()));
    const std::string v1 = patched("v1.glb", 4, 1);
    EXPECT_EQ(loadError(v1), v1 + ": malformed glb: version 1, vdb_bake reads glTF 2.0");
    const std::string bin = patched("bin.glb", 16, 0x004E4942u);
    EXPECT_EQ(loadError(bin), bin + ": malformed glb: the first chunk is not JSON");
}

// Fuzzing regression (mesh_import): this 232-byte PLY, a header whose lines hold NULs and whose
// end_header is broken, made Assimp 5.2's PLY reader loop forever. It must be refused quickly.
TEST(ImportErrors, FuzzFoundPlyHeaderThatHungAssimp) {
    test::TempDir dir;
    std::string bytes = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\npe";
    bytes += std::string(3, '\0') + "roperty float y\ne" + std::string(3, '\0');
    bytes += "erty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_h";
    bytes += std::string(32, '\xe7') + "eader\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 13 2  0\n";
    const std::string p = dir.write("hang.ply", bytes);
    EXPECT_EQ(loadError(p), p + ": malformed PLY header: line 5: control character");
}

// Fuzz-found (session 4): a PLY file named .glb. No importer claims it by extension, Assimp then
// tries its PLY reader on the content, and the broken header hung it as above.
TEST(ImportErrors, FuzzFoundPlyNamedGlbThatHungAssimp) {
    test::TempDir dir;
    std::string bytes = "ply\nformat ascii 1.0 4\nproperti" + std::string(20, '\xff');
    bytes += "ces\nend_header\xefleperty list\xf5" "end_heade2:\n0 0 0\n1 0 0\n0 1 0\n1e";
    bytes += "rtex_indices4 1 3 2 0\n";
    const std::string p = dir.write("hang.glb", bytes);
    EXPECT_EQ(loadError(p), p + ": not a binary glTF file (it does not start with the 'glTF' magic)");
    // The same bytes under another mesh extension reach the PLY header check.
    const std::string q = dir.write("hang.obj", bytes);
    EXPECT_EQ(loadError(q), q + ": malformed PLY header: line 3: non-ASCII byte");
}

// Fuzz-found (session 4): a header with a mangled face property and a second 'face' element made
// Assimp's triangulation hit an ai_assert, which aborts the whole process in Debian's build.
TEST(ImportErrors, FuzzFoundPlyThatAbortedAssimpTriangulation) {
    test::TempDir dir;
    const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
    const std::string body = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 1 3 2 0\n";
    const std::string p = dir.write("abort.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\n" + xyz + "element face 2\n"
        "property list uchar int vertefloat y\nproperty float z\nelement face 2\n"
        "property list uchar int vertex_indices\nend_header\n" + body + "x_indices\nend_header\n" + body);
    EXPECT_EQ(loadError(p), p + ": malformed PLY header: line 8: expected 'property list COUNT_TYPE ITEM_TYPE NAME'");
    const std::string q = dir.write("twice.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\n" + xyz + "element face 2\n"
        "property list uchar int vertex_indices\nelement face 2\nproperty list uchar int vertex_indices\n"
        "end_header\n" + body + body);
    EXPECT_EQ(loadError(q), q + ": malformed PLY header: line 9: element 'face' appears twice");
    EXPECT_EQ(loadError(dir.write("e.ply", "ply\nformat ascii 1.0\nelement vertex\n" + xyz + "end_header\n")),
              dir.path("e.ply") + ": malformed PLY header: line 3: expected 'element NAME COUNT'");
    EXPECT_EQ(loadError(dir.write("t.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty real x\nend_header\n0\n")),
              dir.path("t.ply") + ": malformed PLY header: line 4: expected 'property TYPE NAME'");
    EXPECT_EQ(loadError(dir.write("d.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n0 0\n")),
              dir.path("d.ply") + ": malformed PLY header: line 5: property 'x' appears twice");
    EXPECT_EQ(loadError(dir.write("b.ply", "ply\nformat ascii 1.0\nproperty float x\nelement vertex 1\nend_header\n0\n")),
              dir.path("b.ply") + ": malformed PLY header: line 3: property before any element");
}

// Fuzz-found (session 4): a valid header over a face list of control bytes; Assimp read faces that
// failed an ai_assert in its triangulation (an abort of the whole process in Debian's build).
TEST(ImportErrors, FuzzFoundPlyBodyThatAbortedAssimpTriangulation) {
    test::TempDir dir;
    std::string bytes = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                        "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
                        "end_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n|";
    bytes += std::string(1, '\0') + "3 0 1 2\n4" + std::string(7, '\x1a') + "\xff\xff~\xff\xac-\xc5\x14";
    bytes += std::string(40, '\x1a') + " 0 3 2 0\n";
    const std::string p = dir.write("abort.ply", bytes);
    EXPECT_EQ(loadError(p), p + ": malformed PLY data: line 14: byte 0x7c in an ASCII PLY file (numbers only)");
    // Numbers, nan and inf pass this check (non-finite coordinates are refused later, by name).
    const std::string q = dir.write("nan.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_EQ(loadError(q), q + ": vertex 2 has a non-finite coordinate");
}

// Fuzz-found (session 4, second checkout): 'element vertex 2' over 4 vertex lines; Assimp then
// read faces past its vertices and failed an ai_assert in its triangulation (a process abort).
TEST(ImportErrors, FuzzFoundPlyCountMismatchThatAbortedAssimp) {
    test::TempDir dir;
    const std::string p = dir.write("count.ply",
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n4 1 3 2 0\n");
    EXPECT_EQ(loadError(p), p + ": malformed PLY data: the header announces 4 element lines, the file has 6");
    // Blank lines (a trailing newline, CRLF) do not count.
    const std::string q = dir.write("ok.ply",
        "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
        "element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
        "0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n\r\n\n");
    EXPECT_EQ(loadScene(q).triangleCount(), 1u);
}

TEST(ImportErrors, PlyHeaderGrammar) {
    test::TempDir dir;
    auto err = [&](const std::string& body) { return loadError(dir.write("h.ply", body)); };
    const std::string p = dir.path("h.ply");
    const std::string tri = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                            "element face 1\nproperty list uchar int vertex_indices\n";
    const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    EXPECT_EQ(err("PLY\nformat ascii 1.0\n" + tri + "end_header\n" + body),
              p + ": malformed PLY header: line 1: the file must start with a 'ply' line");
    EXPECT_EQ(err("ply\nformat ascii 2.0\n" + tri + "end_header\n" + body),
              p + ": malformed PLY header: line 2: unsupported PLY version '2.0'");
    EXPECT_EQ(err("ply\nformat text 1.0\n" + tri + "end_header\n" + body),
              p + ": malformed PLY header: line 2: unknown format 'text'");
    EXPECT_EQ(err("ply\n" + tri + "end_header\n" + body),
              p + ": malformed PLY header: line 8: end_header before the format line");
    EXPECT_EQ(err("ply\nformat ascii 1.0\nvertices 3\n" + tri + "end_header\n" + body),
              p + ": malformed PLY header: line 3: unknown keyword 'vertices'");
    EXPECT_EQ(err("ply\nformat ascii 1.0\n" + tri + body),
              p + ": malformed PLY header: line 9: unknown keyword '0'");  // data without end_header
    EXPECT_EQ(err("ply\nformat ascii 1.0\n" + tri),
              p + ": malformed PLY header: no end_header line in the first 64 KiB");
    EXPECT_EQ(err("ply\nformat ascii 1.0\ncomment " + std::string(70000, 'x') + "\n" + tri + "end_header\n"),
              p + ": malformed PLY header: no end_header line in the first 64 KiB");
    // CRLF line ends and UTF-8 comments are valid PLY.
    const std::string crlf = "ply\r\nformat ascii 1.0\r\ncomment auteur: Jos\xc3\xa9\r\n" + tri +
                             "end_header\r\n" + body;
    EXPECT_EQ(loadScene(dir.write("ok.ply", crlf)).triangleCount(), 1u);
}

TEST(ImportErrors, NanVertex) {
    test::TempDir dir;
    std::string p = dir.write("n.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    EXPECT_EQ(loadError(p), p + ": vertex 2 has a non-finite coordinate");
}

TEST(ImportErrors, HugeVertex) {
    test::TempDir dir;
    std::string p = dir.write("h.obj", "v 0 0 0\nv 1e20 0 0\nv 0 1 0\nf 1 2 3\n");
    EXPECT_EQ(loadError(p), p + ": vertex 2 has a coordinate beyond 1e11");
}

TEST(ImportErrors, ZeroTriangles) {
    test::TempDir dir;
    std::string degenerate = dir.write("d.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    EXPECT_EQ(loadError(degenerate), degenerate + ": scene has no triangles (all 1 triangles are degenerate)");
    std::string json = dir.write("e.json", R"({"meshes": []})");
    EXPECT_EQ(loadError(json), json + ": scene has no triangles");
}

TEST(ImportErrors, DegenerateTrianglesAreSkippedAndCounted) {
    test::TempDir dir;
    std::string p = dir.write("d.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
    Scene s = loadScene(p);
    EXPECT_EQ(s.triangleCount(), 1u);
    EXPECT_EQ(s.skippedDegenerate, 1u);
}

TEST(ImportErrors, JsonProblems) {
    test::TempDir dir;
    dir.write("t.obj", kTriObj);
    auto err = [&](const std::string& body) { return loadError(dir.write("s.json", body)); };
    const std::string p = dir.path("s.json");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "mehses": 1})"), p + ": top level: unknown key 'mehses'");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj", "transfrom": {}}]})"), p + ": meshes[0]: unknown key 'transfrom'");
    EXPECT_EQ(err(R"({"meshes": [{"file": "missing.obj"}]})"), dir.path("missing.obj") + ": no such file");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj", "material": {"albedo": 2}}]})"),
              p + ": meshes[0].material.albedo: must be in [0, 1]");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj", "materials": {"nope": {}}}]})"),
              p + ": meshes[0].materials: no material named 'nope' in " + dir.path("t.obj"));
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "point_lights": [{"position": [0, 0]}]})"),
              p + ": point_lights[0]: needs 'position' and 'power'");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "cameras": [{"name": "a", "eye": [0,0,1], "target": [0,0,0], "fov": 190}]})"),
              p + ": cameras[0].fov: must be in (0, 180) degrees");
    // The camera rules of scene/camera_rules.h at load (a zero or view-parallel up was refused
    // only at render, by a message naming neither the file nor the camera).
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "cameras": [{"name": "a", "eye": [0,0,1], "target": [0,0,0], "up": [0,0,0]}]})"),
              p + ": cameras[0] 'a': up is zero or parallel to the view direction");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "cameras": [{"name": "a", "eye": [0,0,1], "target": [0,0,0], "up": [0,0,-3]}]})"),
              p + ": cameras[0] 'a': up is zero or parallel to the view direction");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "cameras": [{"name": "a", "eye": [0,0,1e12], "target": [0,0,0]}]})"),
              p + ": cameras[0] 'a': eye, target and up must be finite coordinates within 1e11 world units");
    // The texts of Scene.from_arrays (scene_arrays_test), which said "coincide" here before.
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "cameras": [{"name": "a", "eye": [0,0,1], "target": [0,0,1]}]})"),
              p + ": cameras[0] 'a': eye and target are the same point");
    // A scene given as a mesh of another scene (sweep 19: "unsupported format '.json' (supported:
    // ..., .json)", which lists what it refuses).
    dir.write("inner.json", R"({"meshes": [{"file": "t.obj"}]})");
    EXPECT_EQ(err(R"({"meshes": [{"file": "inner.json"}]})"),
              dir.path("inner.json") + ": unsupported format '.json' for a mesh (a .json scene is not a mesh "
                                       "of another scene; meshes: .obj, .ply, .gltf, .glb)");
    // A column-major translation: its last row is the translation (sweep 19: dropped silently).
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj", "transform": {"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,0,0,1]}}]})"),
              p + ": meshes[0].transform.matrix: the last row (numbers 13-16) must be 0, 0, 0, 1: an affine "
                  "matrix, row-major (a column-major matrix has its translation there)");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj", "transform": {"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,2]}}]})"),
              p + ": meshes[0].transform.matrix: the last row (numbers 13-16) must be 0, 0, 0, 1: an affine "
                  "matrix, row-major (a column-major matrix has its translation there)");
    EXPECT_EQ(err(R"({"meshes": [{"file": "t.obj"}], "meters_per_unit": -1})"), p + ": meters_per_unit: must be in [1e-06, 1e+06] (micrometre to 1000 km units)");
    EXPECT_NE(err(R"({"meshes": [)").find(p + ": invalid JSON: "), std::string::npos);
    // Fuzz-found (session 4): a number beyond double is nlohmann's out_of_range, not a parse_error;
    // it escaped as a non-vdb_bake exception.
    EXPECT_EQ(err(R"({"meters_per_unit": 2e444})"), p + ": invalid JSON: number overflow parsing '2e444'");
    EXPECT_EQ(err(R"([1, 2])"), p + ": top level: expected an object");
}


// --- The BSDF's parameters (issue #29): glTF metallic-roughness and its extensions, MTL, JSON ---

TEST(Import, GltfMetallicRoughnessAndMaterialExtensions) {
    test::TempDir dir;
    const Scene s = loadScene(dir.write("s.gltf", oneTriangleGltf(R"([
      {"name": "given", "pbrMetallicRoughness": {"metallicFactor": 0.25, "roughnessFactor": 0.3},
       "extensions": {"KHR_materials_ior": {"ior": 1.33},
                      "KHR_materials_transmission": {"transmissionFactor": 0.5},
                      "KHR_materials_specular": {"specularFactor": 0.4}}},
      {"name": "defaults"}])")));
    ASSERT_EQ(s.materials.size(), 2u);
    const Material& g = s.materials[0];
    EXPECT_EQ(g.name, "given");
    EXPECT_FLOAT_EQ(g.metallic, 0.25f);
    EXPECT_FLOAT_EQ(g.roughness, 0.3f);
    EXPECT_FLOAT_EQ(g.ior, 1.33f);
    EXPECT_FLOAT_EQ(g.transmission, 0.5f);
    EXPECT_FLOAT_EQ(g.specular, 0.2f);  // specularFactor / 2: glTF's F0 = factor x F0(ior)
    // glTF's defaults, not Material's: a glTF material without factors is a rough metal.
    const Material& d = s.materials[1];
    EXPECT_EQ(d.metallic, 1.f);
    EXPECT_EQ(d.roughness, 1.f);
    EXPECT_EQ(d.specular, 0.5f);
    EXPECT_EQ(d.ior, 1.5f);
    EXPECT_EQ(d.transmission, 0.f);
    EXPECT_FALSE(d.isLambert());
    // Specular factor 0 and metallic 0: glTF's way to say Lambert.
    const Scene l = loadScene(dir.write("l.gltf", oneTriangleGltf(R"([{"name": "matte",
        "pbrMetallicRoughness": {"metallicFactor": 0},
        "extensions": {"KHR_materials_specular": {"specularFactor": 0}}}])")));
    EXPECT_TRUE(l.materials[0].isLambert());
}

TEST(Import, GltfMaterialTexturesNotReadAreNoted) {
    test::TempDir dir;
    // (metallicRoughnessTexture is read: tests/scene/texture_test.cpp.)
    const Scene s = loadScene(dir.write("s.gltf", oneTriangleGltf(R"([{"name": "m",
        "pbrMetallicRoughness": {"metallicFactor": 0},
        "extensions": {"KHR_materials_specular": {"specularTexture": {"index": 0}}}}])",
        R"("extensionsUsed": ["KHR_materials_specular"], "textures": [{"source": 0}],
           "images": [{"uri": "s.png"}],)")));
    ASSERT_EQ(s.importNotes.size(), 1u);
    EXPECT_EQ(s.importNotes[0], dir.path("s.gltf") +
                                    ": material 'm': its specularTexture is not read (the factor is used)");
    // An emissive texture with a zero emissiveFactor (glTF's default) emits nothing: said so.
    // (One with a factor is read: tests/scene/texture_test.cpp.)
    const Scene e = loadScene(dir.write("e.gltf", oneTriangleGltf(R"([{"name": "lamp",
        "emissiveTexture": {"index": 0}}])",
        R"("textures": [{"source": 0}], "images": [{"uri": "e.png"}],)")));
    ASSERT_EQ(e.importNotes.size(), 1u);
    EXPECT_EQ(e.importNotes[0], dir.path("e.gltf") + ": material 'lamp': its emissiveTexture is not read: the "
                                                     "emission factor (emissiveFactor) is 0");
}

TEST(ImportErrors, GltfMaterialFactorsOutOfRange) {
    test::TempDir dir;
    const std::string p = dir.path("s.gltf");
    const auto err = [&](const std::string& material) {
        return loadError(dir.write("s.gltf", oneTriangleGltf("[" + material + "]")));
    };
    EXPECT_EQ(err(R"({"name": "m", "pbrMetallicRoughness": {"roughnessFactor": 1.5}})"),
              p + ": material 0 ('m'): roughnessFactor must be a number in [0, 1], got 1.5");
    EXPECT_EQ(err(R"({"pbrMetallicRoughness": {"metallicFactor": "1"}})"),
              p + ": material 0: metallicFactor must be a number in [0, 1], got \"1\"");
    EXPECT_EQ(err(R"({"name": "m", "extensions": {"KHR_materials_ior": {"ior": 0.5}}})"),
              p + ": material 0 ('m'): ior must be a number in [1, 1e6], got 0.5");
    EXPECT_EQ(err(R"({"name": "m", "extensions": {"KHR_materials_transmission": {"transmissionFactor": -0.1}}})"),
              p + ": material 0 ('m'): transmissionFactor must be a number in [0, 1], got -0.1");
    EXPECT_EQ(err(R"({"name": "m", "extensions": {"KHR_materials_specular": {"specularFactor": null}}})"),
              p + ": material 0 ('m'): specularFactor must be a number in [0, 1], got null");
    EXPECT_EQ(err(R"({"name": "m", "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": -1}}})"),
              p + ": material 0 ('m'): emissiveStrength must be a finite number >= 0, got -1");
}

TEST(Import, MtlKeysReadAsBlenderWritesThem) {
    test::TempDir dir;
    dir.write("m.mtl",
              "newmtl plastic\nKd 0.5 0.5 0.5\nKs 0.5 0.4 0.3\nNs 250\nNi 1.45\n"
              "newmtl glass\nKd 1 1 1\nd 0.25\nNi 1.5\n"
              "newmtl metal\nKd 0.9 0.6 0.3\nPr 0.2\nNs 1000\nPm 0.8\n"
              "newmtl shiny\nKs 1 1 1\nNs 4000\n"
              "newmtl matte\nKd 0.7 0.7 0.7\nKe 0 0 0\n");
    const Scene s = loadScene(dir.write(
        "t.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 0 0\nv 2 1 0\n"
                 "usemtl plastic\nf 1 2 3\nusemtl glass\nf 2 4 3\nusemtl metal\nf 2 5 4\n"
                 "usemtl shiny\nf 5 6 4\nusemtl matte\nf 1 3 6\n"));
    std::map<std::string, Material> byName;
    for (const Material& m : s.materials) byName[m.name] = m;
    ASSERT_EQ(byName.count("plastic") + byName.count("glass") + byName.count("metal") +
                  byName.count("shiny") + byName.count("matte"), 5u);
    const Material& p = byName["plastic"];
    EXPECT_FLOAT_EQ(p.specular, 0.5f);          // the largest channel of Ks
    EXPECT_FLOAT_EQ(p.roughness, 0.5f);         // 1 - sqrt(250 / 1000)
    EXPECT_FLOAT_EQ(p.ior, 1.45f);
    EXPECT_EQ(p.metallic, 0.f);
    EXPECT_FLOAT_EQ(byName["glass"].transmission, 0.75f);  // 1 - d
    EXPECT_FLOAT_EQ(byName["metal"].roughness, 0.2f);      // Pr wins over a later Ns
    EXPECT_FLOAT_EQ(byName["metal"].metallic, 0.8f);
    EXPECT_EQ(byName["shiny"].roughness, 0.f);             // Ns above 1000: a mirror
    EXPECT_TRUE(byName["matte"].isLambert());              // Kd only: Lambert, as before
}

TEST(ImportErrors, MtlKeysOutOfRangeNameTheLine) {
    test::TempDir dir;
    dir.write("t.obj", std::string("mtllib m.mtl\nusemtl a\n") + kTriObj);
    const std::string mtl = dir.path("m.mtl");
    const auto err = [&](const std::string& line) {
        dir.write("m.mtl", "newmtl a\nKd 0.5 0.5 0.5\n" + line + "\n");
        return loadError(dir.path("t.obj"));
    };
    EXPECT_EQ(err("Ni 0"), mtl + ":3: Ni 0 is not an index of refraction in [1, 1e6]");
    EXPECT_EQ(err("Ks 0.5 1.5 0.5"), mtl + ":3: Ks 1.5 is not a reflectance in [0, 1]");
    EXPECT_EQ(err("Pr -0.1"), mtl + ":3: Pr -0.1 is not a roughness in [0, 1]");
    EXPECT_EQ(err("Pm nan"), mtl + ":3: Pm nan is not a metallic in [0, 1]");
    EXPECT_EQ(err("Ns -5"), mtl + ":3: Ns -5 is not a specular exponent >= 0");
    EXPECT_EQ(err("d 2"), mtl + ":3: d 2 is not a dissolve in [0, 1]");
    EXPECT_EQ(err("Tr x"), mtl + ":3: Tr x is not a transparency in [0, 1]");
    EXPECT_EQ(err("Pm 0x1"), mtl + ":3: Pm 0x1 is not a metallic in [0, 1]");  // decimal only
    EXPECT_EQ(err("Ns inf"), mtl + ":3: Ns inf is not a specular exponent >= 0");
}

TEST(Import, JsonMaterialOverridesTakeTheBsdfParameters) {
    test::TempDir dir;
    dir.write("t.obj", kTriObj);
    const Scene s = loadScene(dir.write("s.json", R"({"meshes": [{"file": "t.obj", "material":
        {"albedo": 0.9, "metallic": 1, "roughness": 0.2, "specular": 0.5, "ior": 1.6,
         "transmission": 0.1}}]})"));
    const Material& m = s.materials[s.triangleMaterial[0]];
    EXPECT_EQ(m.metallic, 1.f);
    EXPECT_FLOAT_EQ(m.roughness, 0.2f);
    EXPECT_EQ(m.specular, 0.5f);
    EXPECT_FLOAT_EQ(m.ior, 1.6f);
    EXPECT_FLOAT_EQ(m.transmission, 0.1f);
    const std::string p = dir.path("s.json");
    const auto err = [&](const std::string& material) {
        return loadError(dir.write("s.json", R"({"meshes": [{"file": "t.obj", "material": )" +
                                                 material + "}]}"));
    };
    EXPECT_EQ(err(R"({"roughness": 1.5})"), p + ": meshes[0].material.roughness: must be in [0, 1]");
    EXPECT_EQ(err(R"({"ior": 0.9})"),
              p + ": meshes[0].material.ior: must be an index of refraction in [1, 1e6]");
    EXPECT_EQ(err(R"({"metallic": "x"})"), p + ": meshes[0].material.metallic: expected a number");
}

}  // namespace
}  // namespace vdb_bake
