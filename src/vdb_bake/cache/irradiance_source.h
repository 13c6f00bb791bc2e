// The irradiance-cache interface the renderer queries: implemented by the octree texture and by
// the kd-tree baselines, so a frame can be rendered with the same rays through either.
#pragma once

#include <cstddef>
#include <memory>

#include <openvdb/openvdb.h>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/query.h"

namespace vdb_bake {

/// Per-thread query object.
class IrradianceLookup {
public:
    virtual ~IrradianceLookup() = default;
    /// Irradiance (W/m^2) at world-space points p[i] on the side unit n[i] points to.
    virtual void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                             size_t count) = 0;
    /// A hint that world-space @p p will be looked up soon: the final gather calls it as each
    /// gather ray hits, so the cache can start loading while the next rays are traced. The
    /// default does nothing.
    virtual void prefetch(const openvdb::Vec3f& p) { (void)p; }
    /// lookupBatch() with each point's footprint[i]: the world-space width of the ray cone that
    /// found the point (gather rays: gatherFootprint in render.h). Called instead of
    /// lookupBatch() when the source usesFootprint(); the default ignores the footprints.
    virtual void lookupFiltered(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                                openvdb::Vec3f* out, size_t count) {
        (void)footprint;
        lookupBatch(p, n, out, count);
    }
    /// Adds the sum of the MIP levels read by lookupFiltered() so far, and their number, to
    /// @p levelSum and @p lookups (nothing for sources without levels).
    virtual void addMipLevelStats(double& levelSum, uint64_t& lookups) const { (void)levelSum, (void)lookups; }
};

/// A shared, read-only cache; makeLookup() gives each thread its own query object.
class IrradianceSource {
public:
    virtual ~IrradianceSource() = default;
    virtual std::unique_ptr<IrradianceLookup> makeLookup() const = 0;
    virtual const char* name() const = 0;
    /// True when lookups depend on the ray footprint (MIP filtering): the renderer then computes
    /// footprints and calls lookupFiltered().
    virtual bool usesFootprint() const { return false; }
};

class OctreeSource : public IrradianceSource {
public:
    /// @param filter   how lookups read the cache (filtered_query.h); Mip needs its MIP levels
    /// @param mipBias  levels added to the level a footprint selects (Mip only)
    explicit OctreeSource(const OctreeCache& cache, CacheFilter filter = CacheFilter::Nearest,
                          float mipBias = 0.f)
        : mCache(cache), mFilter(filter), mBias(mipBias) {}
    std::unique_ptr<IrradianceLookup> makeLookup() const override {
        if (mFilter != CacheFilter::Nearest) {
            struct F : IrradianceLookup {
                F(const OctreeCache& c, float bias) : q(c, bias), nearest(c) {}
                void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                                 size_t count) override {
                    q.lookupBatch(p, n, nullptr, out, count);  // trilinear, level 0
                }
                void lookupFiltered(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                                    openvdb::Vec3f* out, size_t count) override {
                    q.lookupBatch(p, n, footprint, out, count);
                }
                void prefetch(const openvdb::Vec3f& p) override { nearest.prefetch(p); }
                void addMipLevelStats(double& levelSum, uint64_t& lookups) const override {
                    levelSum += q.levelSum();
                    lookups += q.levelLookups();
                }
                FilteredQuery q;
                CacheQuery nearest;  // level 0's records, for prefetching
            };
            return std::make_unique<F>(mCache, mFilter == CacheFilter::Mip ? mBias : 0.f);
        }
        struct L : IrradianceLookup {
            explicit L(const OctreeCache& c) : q(c) {}
            void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                             size_t count) override {
                q.lookupBatch(p, n, out, count);
            }
            void prefetch(const openvdb::Vec3f& p) override { q.prefetch(p); }
            CacheQuery q;
        };
        return std::make_unique<L>(mCache);
    }
    const char* name() const override { return "octree"; }
    bool usesFootprint() const override { return mFilter == CacheFilter::Mip; }

private:
    const OctreeCache& mCache;
    CacheFilter mFilter;
    float mBias;
};

}  // namespace vdb_bake
