// vdb_bake's PLY reader: ASCII and both binary byte orders give the same mesh, polygons are
// triangulated facing one way, and every inconsistency between header and data is one error line.
#include "vdb_bake/scene/ply.h"

#include <cstring>
#include <random>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

std::string plyError(const std::string& path) {
    try {
        readPly(path);
    } catch (const InputError& e) {
        return e.what();
    }
    ADD_FAILURE() << "readPly(" << path << ") did not throw InputError";
    return "";
}

/// Appends @p v in the given byte order.
template <typename T>
void put(std::string& out, T v, bool bigEndian) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof v);
    if (bigEndian) std::reverse(b, b + sizeof b);
    out.append(b, sizeof b);
}

const float kVerts[5][3] = {{0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0}, {1, 1, 3}};

/// Five vertices (float x y z plus an unused uchar and an unused list), a quad, a triangle, a
/// line (skipped) and an 'edge' element that is read over.
std::string binaryPly(bool bigEndian) {
    std::string s = std::string("ply\nformat ") + (bigEndian ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\ncomment made by ply_test\nelement vertex 5\nproperty float x\nproperty uchar red\n"
                    "property float y\nproperty float z\nproperty list uchar short unused\n"
                    "element face 3\nproperty list uchar int vertex_indices\nproperty ushort flags\n"
                    "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    for (const auto& v : kVerts) {
        put(s, v[0], bigEndian);
        put(s, uint8_t(255), bigEndian);
        put(s, v[1], bigEndian);
        put(s, v[2], bigEndian);
        put(s, uint8_t(2), bigEndian);
        put(s, int16_t(-1), bigEndian);
        put(s, int16_t(7), bigEndian);
    }
    const std::vector<std::vector<int32_t>> faces = {{0, 1, 2, 3}, {0, 1, 4}, {2, 3}};
    for (const auto& f : faces) {
        put(s, uint8_t(f.size()), bigEndian);
        for (int32_t i : f) put(s, i, bigEndian);
        put(s, uint16_t(9), bigEndian);
    }
    put(s, int32_t(0), bigEndian);
    put(s, int32_t(1), bigEndian);
    return s;
}

const char* kAsciiPly =
    "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty uchar red\nproperty float y\n"
    "property float z\nproperty list uchar short unused\nelement face 3\n"
    "property list uchar int vertex_indices\nproperty ushort flags\nelement edge 1\nproperty int vertex1\n"
    "property int vertex2\nend_header\n"
    "0 255 0 0 2 -1 7\n2 255 0 0 2 -1 7\n2 255 2 0 2 -1 7\n0 255 2 0 2 -1 7\n1 255 1 3 2 -1 7\n"
    "4 0 1 2 3 9\n3 0 1 4 9\n2 2 3 9\n0 1\n";

TEST(Ply, AsciiAndBothBinaryByteOrdersReadTheSameMesh) {
    test::TempDir dir;
    const PlyMesh a = readPly(dir.write("a.ply", kAsciiPly));
    const PlyMesh le = readPly(dir.write("le.ply", binaryPly(false)));
    const PlyMesh be = readPly(dir.write("be.ply", binaryPly(true)));
    for (const PlyMesh* m : {&a, &le, &be}) {
        ASSERT_EQ(m->positions.size(), 5u);
        for (int v = 0; v < 5; ++v)
            EXPECT_EQ(m->positions[size_t(v)], glm::dvec3(kVerts[v][0], kVerts[v][1], kVerts[v][2])) << v;
        ASSERT_EQ(m->triangles.size(), 3u);  // the quad in two, the triangle; the line is skipped
        EXPECT_EQ(m->triangles[0], (std::array<uint32_t, 3>{0, 1, 2}));
        EXPECT_EQ(m->triangles[1], (std::array<uint32_t, 3>{0, 2, 3}));
        EXPECT_EQ(m->triangles[2], (std::array<uint32_t, 3>{0, 1, 4}));
        EXPECT_EQ(m->skippedFaces, 1u);
    }
}

TEST(Ply, PolygonsAreTriangulatedFacingOneWay) {
    test::TempDir dir;
    // A concave quad listed from vertex 1: the dent is at vertex 2, so the first diagonal (1-3)
    // would give one half facing -z; the reader cuts along 2-0.
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 5\nproperty double x\nproperty double y\n"
                             "property double z\nelement face 2\nproperty list uchar uint vertex_index\nend_header\n";
    const PlyMesh m = readPly(dir.write("q.ply", head + "0 0 0\n4 0 0\n1 1 0\n0 4 0\n2 6 0\n4 1 2 3 0\n5 0 1 2 4 3\n"));
    ASSERT_EQ(m.triangles.size(), 2u + 3u);
    for (size_t t = 0; t < 2; ++t) {
        const auto& tri = m.triangles[t];
        const glm::dvec3 n = glm::cross(m.positions[tri[1]] - m.positions[tri[0]], m.positions[tri[2]] - m.positions[tri[0]]);
        EXPECT_GT(n.z, 0.0) << "triangle " << t;
    }
    EXPECT_EQ(m.triangles[0], (std::array<uint32_t, 3>{2, 3, 0}));  // diagonal 2-0
    EXPECT_EQ(m.triangles[1], (std::array<uint32_t, 3>{2, 0, 1}));
    EXPECT_EQ(m.triangles[4], (std::array<uint32_t, 3>{0, 4, 3}));  // the pentagon as a fan from 0
}

TEST(Ply, SceneGetsTheDefaultMaterial) {
    test::TempDir dir;
    const Scene s = loadScene(dir.write("s.ply", binaryPly(false)));
    ASSERT_EQ(s.materials.size(), 1u);
    EXPECT_EQ(s.materials[0].name, "DefaultMaterial");  // as an OBJ file without a .mtl
    EXPECT_EQ(s.materials[0].albedo, glm::vec3(0.6f));
    EXPECT_EQ(s.triangleCount(), 3u);
    EXPECT_EQ(s.skippedDegenerate, 1u);  // the two-vertex face
}

TEST(PlyErrors, BinaryDataInconsistentWithTheHeader) {
    test::TempDir dir;
    const std::string good = binaryPly(false);
    const size_t body = good.find("end_header\n") + 11;
    auto err = [&](const std::string& bytes) { return plyError(dir.write("b.ply", bytes)); };
    const std::string p = dir.path("b.ply");
    // Cut inside the first face: the face count check passes (3 faces of 3+ bytes fit), its list
    // does not, or its flags after the list do not.
    EXPECT_EQ(err(good.substr(0, body + 90 + 10)),
              p + ": malformed PLY data: a list of 4 items runs past the end of the file");
    EXPECT_EQ(err(good.substr(0, body + 90 + 17)), p + ": malformed PLY data: the file ends inside element data (flags)");
    EXPECT_EQ(err(good.substr(0, body + 30)),
              p + ": malformed PLY data: element 'vertex' announces 5 instances of 14+ bytes, the file has 30 left");
    EXPECT_EQ(err(good + "xyz"), p + ": malformed PLY data: 3 bytes after the last element the header announces");
    EXPECT_EQ(readPly(dir.write("nl.ply", good + "\r\n")).triangles.size(), 3u);  // a trailing line end is fine
    std::string huge = good;
    huge.replace(huge.find("element vertex 5"), 16, "element vertex 900000000");
    EXPECT_EQ(err(huge).rfind(p + ": malformed PLY data: element 'vertex' announces 900000000 instances of 14+ bytes, "
                                  "the file has ", 0), 0u) << err(huge);
    huge.replace(huge.find("element vertex 900000000"), 24, "element vertex 9000000000");
    EXPECT_EQ(err(huge), p + ": malformed PLY header: element 'vertex' announces 9000000000 vertices; at most 2^32 - 1");
    // The first vertex's 'unused' list count (at byte 13 of the body) set to 200 runs past the end.
    std::string list = good;
    list[body + 13] = char(200);
    EXPECT_EQ(err(list), p + ": malformed PLY data: a list of 200 items runs past the end of the file");
    // The first face's first index: 5 is past the 5 vertices, -1 is negative.
    const size_t face0 = body + 5 * 18 + 1;  // vertices of 18 bytes, then the first face's count
    std::string idx = good;
    const int32_t five = 5, minusOne = -1;
    std::memcpy(idx.data() + face0, &five, 4);
    EXPECT_EQ(err(idx), p + ": face 1 references vertex 6 of 5");
    std::memcpy(idx.data() + face0, &minusOne, 4);
    EXPECT_EQ(err(idx), p + ": face 1 references vertex -1 of 5");
    // A signed list count below zero.
    std::string neg = good;
    neg.replace(neg.find("property list uchar int vertex_indices"), 38, "property list  char int vertex_indices");
    neg[face0 - 1] = char(-3);
    EXPECT_EQ(err(neg), p + ": malformed PLY data: a list of element 'face' has the negative count -3");
}

TEST(PlyErrors, AsciiDataInconsistentWithTheHeader) {
    test::TempDir dir;
    const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    auto err = [&](const std::string& body) { return plyError(dir.write("a.ply", head + body)); };
    const std::string p = dir.path("a.ply");
    EXPECT_EQ(err("0 0 0\n1 0 0\n0 1 0 5\n3 0 1 2\n"),
              p + ": malformed PLY data: line 12: more values than element 'vertex' has properties");
    EXPECT_EQ(err("0 0 0\n1 0\n0 1 0\n3 0 1 2\n"),
              p + ": malformed PLY data: line 11: fewer values than the header announces (z)");
    EXPECT_EQ(err("0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n"),
              p + ": malformed PLY data: line 13: '1.5' is not an integer (vertex_indices has type int)");
    EXPECT_EQ(err("0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n"), p + ": face 1 references vertex -2 of 3");
    EXPECT_EQ(err("0 0 0\n1 0 0\n0 1 0\n5 0 1 2\n"),
              p + ": malformed PLY data: line 13: fewer values than the header announces (vertex_indices)");
    EXPECT_EQ(readPly(dir.write("ok.ply", head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 \t\n")).triangles.size(), 1u);
}

TEST(PlyErrors, HeaderWithoutWhatAMeshNeeds) {
    test::TempDir dir;
    auto err = [&](const std::string& header) { return plyError(dir.write("h.ply", "ply\nformat ascii 1.0\n" + header + "end_header\n")); };
    const std::string p = dir.path("h.ply");
    EXPECT_EQ(err("element face 0\nproperty list uchar int vertex_indices\n"), p + ": malformed PLY header: no 'vertex' element");
    EXPECT_EQ(err("element vertex 0\nproperty float x\nproperty float z\n"),
              p + ": malformed PLY header: element 'vertex' has no scalar property 'y'");
    const std::string xyz = "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n";
    EXPECT_EQ(err(xyz + "element face 1\nproperty list uchar int corners\n"),
              p + ": malformed PLY header: element 'face' has no list property 'vertex_indices'");
    EXPECT_EQ(err(xyz + "element face 1\nproperty int vertex_indices\n"),
              p + ": malformed PLY header: property 'vertex_indices' of element 'face' must be a list");
    EXPECT_EQ(err(xyz + "element face 1\nproperty list uchar float vertex_indices\n"),
              p + ": malformed PLY header: property 'vertex_indices' of element 'face' must have integer items");
    EXPECT_EQ(err(xyz + "element face 1\nproperty list float int vertex_indices\n"),
              p + ": malformed PLY header: line 8: a list count must have an integer type");
    // A point cloud reads (no faces); loadScene then says there is nothing to bake.
    EXPECT_EQ(readPly(dir.write("pts.ply", "ply\nformat ascii 1.0\n" + xyz + "end_header\n")).triangles.size(), 0u);
}

// Random byte changes to a binary PLY: each file reads or is refused with an InputError, never a
// crash or a hang (a sanitizer build checks memory too). scripts/fuzz.sh mesh_import does this at scale.
TEST(PlyErrors, CorruptBinaryFilesReadOrAreRefused) {
    test::TempDir dir;
    const std::string good = binaryPly(false);
    std::mt19937 rng(7);
    size_t refused = 0;
    for (int i = 0; i < 3000; ++i) {
        std::string b = good;
        for (int k = 0; k < 3; ++k) b[rng() % b.size()] = char(rng() & 0xff);
        try {
            readPly(dir.write("m.ply", b));
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()).rfind(dir.path("m.ply") + ": ", 0), 0u) << e.what();
            ++refused;
        }
    }
    EXPECT_GT(refused, 0u);
}

}  // namespace
}  // namespace vdb_bake
