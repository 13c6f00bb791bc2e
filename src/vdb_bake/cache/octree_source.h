// The octree texture as the renderer's irradiance source (cache/irradiance_source.h): nearest
// voxel lookups (cache/query.h) or filtered ones (cache/filtered_query.h).
//
// Pipeline position: cache -> **render**; the kd-tree baselines' sources are in
// baseline/photon_map.h.
#pragma once

#include <memory>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/cache/query.h"

namespace vdb_bake {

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
                void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n,
                                 openvdb::Vec3f* out, size_t count) override {
                    q.lookupBatch(p, n, nullptr, out, count);  // trilinear, level 0
                }
                void lookupFiltered(const openvdb::Vec3f* p, const openvdb::Vec3f* n,
                                    const float* footprint, openvdb::Vec3f* out,
                                    size_t count) override {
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
