// PLY reader (ASCII, binary little- and big-endian), vdb_bake's own.
//
// Assimp 5.2's PLY reader hung on malformed headers and aborted the whole process (ai_assert in
// Debian's build) on inconsistent data: four findings of the mesh_import fuzzer,
// and binary data could not be checked from outside. This reader replaces it. It takes the
// positions of element "vertex" (properties x, y, z of any numeric type) and the polygons of
// element "face" (list property vertex_indices or vertex_index, integer items); every other
// element and property is read over and ignored. Every count and index is bounded by the file's
// bytes and the vertex count before anything is allocated. Polygons are triangulated: a quad
// along the diagonal that keeps both halves facing the same way, larger polygons as a fan from
// their first vertex (exact for convex polygons).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace vdb_bake {

struct PlyMesh {
    std::vector<glm::dvec3> positions;
    std::vector<std::array<uint32_t, 3>> triangles;
    uint64_t skippedFaces = 0;  ///< faces with fewer than 3 vertices (points, lines)
};

/// Reads @p path. Throws InputError "PATH: malformed PLY header: ...", "PATH: malformed PLY
/// data: ..." or "PATH: face N references vertex I of V" naming the first problem.
PlyMesh readPly(const std::string& path);

}  // namespace vdb_bake
