#include "vdb_bake/pipeline/query_job.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void validate(const QueryJobOptions& o, const BakeJobResult& bake, bool haveFootprints) {
    if (o.filter != CacheFilter::Nearest && isPhotonMap(bake.backend))
        throw UsageError(std::string(VDB_OPT("filter") " ") + cacheFilterName(o.filter) +
                         ": applies to the octree backend only, not " +
                         cacheBackendName(bake.backend));
    if (o.mipBias != 0.f && o.filter != CacheFilter::Mip)
        throw UsageError(VDB_OPT("mip_bias") ": applies to " VDB_OPT("filter") " mip only");
    validateMipBias(o.mipBias);
    if (o.filter == CacheFilter::Mip) {
        if (bake.cache && bake.cache->mipLevelCount() == 0)
            throw UsageError(
                VDB_OPT("filter") " mip: the bake has no MIP levels (bake it with " VDB_OPT(
                    "mip_levels") " K)");
        if (!haveFootprints)
            throw UsageError(
                VDB_OPT("filter") " mip: needs a footprint per point (the ray cone's width)");
    } else if (haveFootprints) {
        throw UsageError(std::string("footprints: only used with " VDB_OPT("filter") " mip, not ") +
                         cacheFilterName(o.filter));
    }
}

namespace {

std::string row(const char* what, size_t i, const openvdb::Vec3f& v) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s[%zu]: (%g, %g, %g)", what, i, double(v[0]), double(v[1]),
                  double(v[2]));
    return buf;
}

// The points' values, before any is looked up (so nothing is written for a bad row): a point
// that is not finite or a normal without a direction has no answer, and a footprint that is
// negative or not finite no level (NaN compared false everywhere and read the finest).
// How far from 1 a normal's length may be: a float normalization is within ~1e-7, one stored
// with 4 significant digits within ~1e-4; the lookup's 16-bit quantization resolves 3e-5.
constexpr double kUnitTolerance = 1e-3;

void checkValues(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                 size_t count) {
    for (size_t i = 0; i < count; ++i) {
        if (!std::isfinite(p[i][0]) || !std::isfinite(p[i][1]) || !std::isfinite(p[i][2]))
            throw UsageError(row("points", i, p[i]) + " is not finite");
        const openvdb::Vec3f& v = n[i];
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
            throw UsageError(row("normals", i, v) + " is not finite");
        if (v[0] == 0.f && v[1] == 0.f && v[2] == 0.f)
            throw UsageError(row("normals", i, v) + " has no direction (a unit normal is needed)");
        // The lookup clamps each component to [-1, 1] and does not normalize: (5, 1, 0) was read
        // as (1, 1, 0), 34 degrees off, and (0, 1e-30, 0) as no direction (black), silently.
        const double length =
            std::sqrt(double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2]);
        if (std::abs(length - 1.0) > kUnitTolerance) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%g", length);
            throw UsageError(row("normals", i, v) + " is not a unit vector (length " + buf +
                             "; normalize the normals)");
        }
        if (footprint && !(footprint[i] >= 0.f && std::isfinite(footprint[i]))) {
            char buf[96];
            std::snprintf(buf, sizeof buf, "footprints[%zu]: %g", i, double(footprint[i]));
            throw UsageError(std::string(buf) +
                             " is not a width (a finite number >= 0 of world units)");
        }
    }
}

}  // namespace

void queryJob(const BakeJobResult& bake, const openvdb::Vec3f* p, const openvdb::Vec3f* n,
              const float* footprint, openvdb::Vec3f* out, size_t count,
              const QueryJobOptions& options, const JobContext& context) {
    using namespace detail;
    runJob(
        context,
        [&] {
            validate(options, bake, footprint != nullptr);
            checkLit(bake);  // zeros everywhere, as render refuses it
            checkValues(p, n, footprint, count);
        },
        [&](std::chrono::steady_clock::time_point, const JobReport&) {
            const std::unique_ptr<IrradianceSource> source =
                bake.source(options.filter, options.mipBias);
            // One lookup per worker thread, made on its first chunk (a CacheQuery owns an
            // accessor and its batch buffers).
            tbb::enumerable_thread_specific<std::unique_ptr<IrradianceLookup>> lookups(
                [&] { return source->makeLookup(); });
            const size_t chunks = (count + kQueryChunk - 1) / kQueryChunk;
            tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks, 1),
                              [&](const tbb::blocked_range<size_t>& range) {
                                  IrradianceLookup& lookup = *lookups.local();
                                  for (size_t c = range.begin(); c != range.end(); ++c) {
                                      checkInterrupt(context.interrupter);
                                      const size_t first = c * kQueryChunk;
                                      const size_t m = std::min(kQueryChunk, count - first);
                                      if (footprint)
                                          lookup.lookupFiltered(p + first, n + first,
                                                                footprint + first, out + first, m);
                                      else
                                          lookup.lookupBatch(p + first, n + first, out + first, m);
                                  }
                              });
            return 0;
        });
}

}  // namespace vdb_bake
