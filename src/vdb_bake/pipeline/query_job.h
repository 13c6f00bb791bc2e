// Irradiance queries on a bake for many points at once: what a script or a DCC asks of a cache
// (the Python module's Cache.query, python/), as the renderer reads it.
//
// Pipeline position: bake in memory (bake_job.h, load_bake_job.h) -> **queries** -> the
// caller's arrays. The points are cut into fixed chunks of kQueryChunk points run in parallel
// (TBB), each chunk through one lookup of the bake's irradiance source (cache/irradiance_source.h:
// the batched nearest lookup CacheQuery::lookupBatch, the filtered FilteredQuery::lookupBatch,
// or a kd-tree map's). Every point's answer depends on that point alone, so the result is
// identical at any thread count.
#pragma once

#include <cstddef>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/job.h"

namespace vdb_bake {

/// Points per parallel task of queryJob (and per interrupt check).
inline constexpr size_t kQueryChunk = 4096;

struct QueryJobOptions {
    /// How the octree cache is read (`render --filter`): nearest (the default), trilinear at
    /// level 0, or mip (by each point's footprint; needs MIP levels and footprints).
    CacheFilter filter = CacheFilter::Nearest;
    float mipBias = 0.f;  ///< mip: levels added to every footprint's level (`--mip-bias`)
};

/// Throws UsageError naming the option when @p options cannot apply to @p bake: a filter other
/// than nearest on a kd-tree bake, mip on a bake without MIP levels, a bias out of
/// [-kMaxMipBias, kMaxMipBias] or without mip, mip without @p haveFootprints.
void validate(const QueryJobOptions& options, const BakeJobResult& bake, bool haveFootprints);

/// Irradiance in W/m^2 at @p count world-space points @p p on the side of the surface the unit
/// world-space normals @p n point to, written to @p out (black where no cluster matches).
/// @p footprint (mip only, else null): per point, the world-space width of the ray cone that
/// found it (render.h, gatherFootprint). Runs on context.threads threads; stops with
/// Interrupted when context.interrupter fires (between chunks; @p out then partly written).
/// Throws UsageError naming the row, before any lookup, for a point or normal that is not
/// finite, a zero normal, or a footprint that is negative or not finite.
void queryJob(const BakeJobResult& bake, const openvdb::Vec3f* p, const openvdb::Vec3f* n,
              const float* footprint, openvdb::Vec3f* out, size_t count,
              const QueryJobOptions& options = {}, const JobContext& context = {});

}  // namespace vdb_bake
