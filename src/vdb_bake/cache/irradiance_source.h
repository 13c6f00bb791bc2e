// The irradiance-cache interface the renderer queries: implemented by the octree texture and by
// the kd-tree baselines, so a frame can be rendered with the same rays through either.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "vdb_bake/util/openvdb.h"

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
    virtual void lookupFiltered(const openvdb::Vec3f* p, const openvdb::Vec3f* n,
                                const float* footprint, openvdb::Vec3f* out, size_t count) {
        (void)footprint;
        lookupBatch(p, n, out, count);
    }
    /// Adds the sum of the MIP levels read by lookupFiltered() so far, and their number, to
    /// @p levelSum and @p lookups (nothing for sources without levels).
    virtual void addMipLevelStats(double& levelSum, uint64_t& lookups) const {
        (void)levelSum, (void)lookups;
    }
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

}  // namespace vdb_bake
