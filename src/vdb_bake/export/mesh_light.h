// The baked light carried on a triangle mesh: what every mesh exporter (glTF's COLOR_0, USD's
// primvar, the Blender add-on's colour attribute through the Python module) writes instead of
// the octree, so a renderer or engine that knows nothing of vdb_bake shows the global
// illumination by interpolating vertex colours.
//
// Pipeline position: bake in memory (an IrradianceSource, cache/irradiance_source.h) + a mesh
// -> **per-corner light** -> the exporters (export/gltf_export.h, usd_export.h) and the Python
// module.
//
// Each triangle corner gets the diffuse light of its surface, E/pi (W/(sr m^2): the outgoing
// radiance of a white Lambert surface, so a renderer shows albedo x light), looked up on the
// triangle's front side (counter-clockwise, as everywhere in vdb_bake) — or on its back side
// when the front receives no light at all and the back does (a one-sided wall wound away from
// the room). Vertex colours interpolate linearly, the cache does not: the mesh is refined by
// splitting edges (shared edges split once, so no T-junction opens) wherever the light at an
// edge's midpoint or a triangle's centre differs from the corners' interpolation by more than
// `tolerance` (relative, MeshLightOptions), until it does not, an edge is shorter than
// `min_edge` (a voxel: the cache holds no finer detail) or the mesh reaches `max_triangles`
// (the worst edges are split first). The result keeps, for each output corner, its source
// triangle and barycentric coordinates there, so a caller interpolates its own attributes (UVs,
// custom normals) onto the refined mesh.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <glm/glm.hpp>

#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/progress_fn.h"

namespace vdb_bake {

struct MeshLightOptions {
    static constexpr float kDefaultTolerance = 0.05f;
    static constexpr int64_t kDefaultMaxTriangles = 2'000'000;
    /// Largest relative difference between the light at an edge midpoint or a triangle centre
    /// and the corners' linear interpolation there, as a fraction of the interpolated luminance
    /// (or of 5 % of the mesh's mean luminance where that is larger: dark corners are not
    /// refined for noise); > 0. A tolerance of 1 or more refines only gross errors.
    std::optional<float> tolerance;
    /// Cap on the refined mesh's triangle count (at least the input's; refinement stops at
    /// it).
    std::optional<int64_t> maxTriangles;
    /// Edges shorter than this (world units) are not split: the cache's voxel size; > 0.
    float minEdge = 0.f;
    /// When false the mesh is not refined (corners only).
    bool refine = true;

    float toleranceOrDefault() const { return tolerance.value_or(kDefaultTolerance); }
    int64_t maxTrianglesOrDefault() const { return maxTriangles.value_or(kDefaultMaxTriangles); }
};

/// Throws UsageError naming the option for a tolerance that is not a finite number > 0, a
/// triangle cap below 1 or above 2^31, or a min_edge that is negative or not finite.
void validate(const MeshLightOptions& options);

struct LitMesh {
    /// Vertices: the input's first (same order), then the edge midpoints added.
    std::vector<glm::vec3> positions;
    std::vector<std::array<uint32_t, 3>> triangles;
    /// Per output triangle, the input triangle it lies in.
    std::vector<uint32_t> parent;
    /// Per output corner (3 per triangle), its barycentric coordinates in the parent triangle
    /// (weights of the parent's corners 0, 1, 2).
    std::vector<glm::vec3> barycentric;
    /// Per output corner, the diffuse light E/pi, W/(sr m^2), linear RGB.
    std::vector<glm::vec3> light;
    /// Per output triangle: 1 when its light is the back side's (see the top of this file).
    std::vector<uint8_t> backSide;

    size_t triangleCount() const { return triangles.size(); }
};

struct MeshLightStats {
    size_t inputTriangles = 0, outputTriangles = 0;
    size_t lookups = 0;       ///< irradiance lookups made
    int rounds = 0;           ///< refinement rounds that split edges
    bool capped = false;      ///< refinement stopped at max_triangles with edges left to split
    double worstError = 0.0;  ///< largest relative error left at a tested point (see tolerance)
    size_t backSideTriangles = 0;
};

/// The diffuse light E/pi, W/(sr m^2), at world points @p points on the sides @p normals point
/// to (unit), looked up from @p source in parallel into @p light (resized). Deterministic.
/// Throws Interrupted when @p interrupter fires.
void lookupLight(const IrradianceSource& source, const std::vector<glm::vec3>& points,
                 const std::vector<glm::vec3>& normals, std::vector<glm::vec3>& light,
                 const Interrupter* interrupter = nullptr);

/// Lights the mesh (@p positions, @p triangles: world space, counter-clockwise front) from
/// @p source (the bake it lights must be of the same geometry). Degenerate triangles (no area)
/// get black corners and are not refined. Deterministic: the result depends on the inputs only,
/// not on the thread count. Throws UsageError for a triangle index out of range or a position
/// that is not finite, Interrupted when @p interrupter fires.
LitMesh lightMesh(const std::vector<glm::vec3>& positions,
                  const std::vector<std::array<uint32_t, 3>>& triangles,
                  const IrradianceSource& source, const MeshLightOptions& options,
                  MeshLightStats* stats = nullptr, const Interrupter* interrupter = nullptr,
                  const ProgressFn& progress = {});

}  // namespace vdb_bake
