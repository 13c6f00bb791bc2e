// Filtered irradiance lookups: trilinear within one level of the cache and quadrilinear across
// its MIP levels (mip.h), the level chosen from the footprint of the ray that found the point.
//
// Pipeline position: cache -> image. A separate path from CacheQuery::lookup / lookupBatch,
// which stay the renderer's default (one voxel, no filtering); this one is built on
// CacheQuery::matchStencil, the same per-voxel cluster match.
//
// Trilinear at level l: the 8 level-l voxel centres around p (index space) get the usual
// trilinear weights; each contributes the irradiance of its cluster matching the query normal
// (best |cos| > 0.7; the sign picks the side). Voxels without a matching cluster — empty, or
// holding only surfaces of another orientation — are left out and the weights renormalised
// over the others, so a surface does not darken where it ends and a wall does not bleed into
// the floor beside it. The voxel containing p is one of the 8 and always weighs >= 1/8, so the
// answer is black only where the nearest lookup is too. A linear irradiance over a plane is
// reproduced exactly between voxel centres.
//
// Pieces (cache.h): across a wall thinner than a voxel the 8 voxels of a stencil
// lie on both sides of it, and a coarse MIP voxel merges the pieces of the split clusters it
// covers. So a filtered lookup never blends light across a separator:
//  * Level 0, a stencil with a split cluster (kSplitBit on a matched record; other stencils take
//    the plain path above, unchanged). The query's own voxel (the one the nearest lookup reads)
//    answers with its piece holding p, as the nearest lookup. Another split voxel answers with
//    its piece whose side mask is p's against its separators, or not at all. Every sample other
//    than the own voxel's must then lie on p's side of the own piece's separators, judged at the
//    piece's representative point, or for an unsplit voxel at its centre moved along n into p's
//    tangent plane (a neighbour wholly beyond the wall standing in the query's voxel is left
//    out). The weights are renormalised over the samples left; the own voxel always stays.
//  * Levels >= 1: a stencil with a coarse voxel covering a split cluster
//    (OctreeCache::mipSplitBits) is not used; the lookup reads the next finer level instead,
//    down to level 0 (and does not blend in the coarser of its two levels when that one is such
//    a stencil). Near split voxels the mip filter is therefore as sharp as the finest clean level.
// Not handled: a wall on the face between two unsplit voxels (no separator is stored there).
//
// Level selection: a footprint of width w (world units) maps to the continuous level
//     lod = clamp(log2(w / voxel_size_0) + bias, 0, K),
// so a footprint one level-l voxel wide reads level l. The answer blends the two nearest
// levels linearly (floor(lod) and the next, weights 1 - frac, frac; renormalised if one of them
// has no matching cluster). Footprints of gather rays: render.h (gatherFootprint).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

/// How the renderer reads the octree cache (`render --filter`).
enum class CacheFilter {
    Nearest,    ///< the voxel containing the point (CacheQuery; the default)
    Trilinear,  ///< trilinear over level 0
    Mip         ///< quadrilinear over the MIP levels, by ray footprint
};
inline constexpr EnumName<CacheFilter> kCacheFilterNames[] = {{CacheFilter::Nearest, "nearest"},
                                                              {CacheFilter::Trilinear, "trilinear"},
                                                              {CacheFilter::Mip, "mip"}};

/// Parses "nearest", "trilinear" or "mip"; throws UsageError naming --filter otherwise.
CacheFilter parseCacheFilter(const std::string& s);
const char* cacheFilterName(CacheFilter f);

/// Largest |mip bias|, in levels.
inline constexpr float kMaxMipBias = 16.f;
/// Throws UsageError naming the option `mip_bias` unless |@p bias| <= kMaxMipBias levels.
void validateMipBias(double bias);

class FilteredQuery {
public:
    /// Reads @p cache (level 0) and its MIP levels. @p bias (levels, may be negative) is added
    /// to every level chosen from a footprint. One FilteredQuery per thread.
    explicit FilteredQuery(const OctreeCache& cache, float bias = 0.f);

    /// Number of MIP levels above level 0 (K).
    int levels() const { return int(mLevels.size()) - 1; }

    /// Continuous level for a footprint of width @p footprint, world units (see above). Zero for
    /// non-positive or NaN footprints.
    float levelOf(float footprint) const;

    /// Trilinear irradiance (W/m^2) at level @p level (0 ... levels()) at world-space @p p on
    /// the side unit @p n points to. Writes @p out and returns true when one of the 8 voxels
    /// has a matching cluster; returns false with @p out black otherwise.
    bool trilinear(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                   openvdb::Vec3f& out);

    /// Quadrilinear irradiance at world-space @p p, side @p n, for a ray footprint of
    /// @p footprint world units; black where no level has a matching cluster.
    openvdb::Vec3f lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n, float footprint);

    /// lookup() for @p count points; @p footprint may be null (level 0, trilinear). Faster per
    /// point than single lookups: the stencils' records of all points are prefetched first, so
    /// their cache misses overlap.
    void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                     openvdb::Vec3f* out, size_t count);

    /// Sum of the levels lookup() chose (levelOf) and the number of such lookups so far: their
    /// ratio is the mean level a render read, for tuning --mip-bias.
    double levelSum() const { return mLevelSum; }
    uint64_t levelLookups() const { return mLevelLookups; }

private:
    // Level-@p level index space: the stencil's lower corner and the trilinear fractions.
    void stencil(int level, const openvdb::Vec3f& p, int base[3], float frac[3]) const;
    void prefetchStencil(int level, const openvdb::Vec3f& p) const;
    // What a level's stencil found: no matching cluster, an answer, or an answer from coarse
    // voxels that merged a split cluster's pieces (see "Pieces" above).
    enum { kNotFound = 0, kFound = 1, kSplitBelow = 2 };
    int trilinearAt(int level, const int base[3], const float frac[3], const openvdb::Vec3f& n,
                    const openvdb::Vec3f& p, openvdb::Vec3f& out);
    int trilinearLevel(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                       openvdb::Vec3f& out);
    // Level 0 with a split cluster in the stencil (see "Pieces" above).
    int separated(const int base[3], const float frac[3], const float w[8], int found,
                  const QueryRecord* const rec[8], const int side[8], const openvdb::Vec3f& n,
                  const openvdb::Vec3f& p, openvdb::Vec3f& out);
    openvdb::Vec3f blend(float lod, const openvdb::Vec3f& p, const openvdb::Vec3f& n);

    struct Level {
        std::unique_ptr<CacheQuery> query;
        /// Levels >= 1 of a cache with split clusters: OctreeCache::mipSplitBits() of the level.
        const std::vector<uint64_t>* splitBits = nullptr;
        openvdb::Vec3f origin;  ///< world-space centre of the level's voxel (0,0,0)
        float invVoxel;         ///< 1 / voxel size, 1/world units
    };
    std::vector<Level> mLevels;
    std::vector<float> mBatchLod;
    float mInvVoxel0, mBias;
    double mLevelSum = 0.0;
    uint64_t mLevelLookups = 0;
};

}  // namespace vdb_bake
