// The irradiance-cache interface the renderer queries: implemented by the octree texture and by
// the kd-tree baselines, so a frame can be rendered with the same rays through either.
#pragma once

#include <cstddef>
#include <memory>

#include <openvdb/openvdb.h>

#include "vdb_bake/cache/cache.h"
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
};

/// A shared, read-only cache; makeLookup() gives each thread its own query object.
class IrradianceSource {
public:
    virtual ~IrradianceSource() = default;
    virtual std::unique_ptr<IrradianceLookup> makeLookup() const = 0;
    virtual const char* name() const = 0;
};

class OctreeSource : public IrradianceSource {
public:
    explicit OctreeSource(const OctreeCache& cache) : mCache(cache) {}
    std::unique_ptr<IrradianceLookup> makeLookup() const override {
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

private:
    const OctreeCache& mCache;
};

}  // namespace vdb_bake
