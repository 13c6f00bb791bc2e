// kd-tree photon maps: the baseline vdb_bake's octree texture is measured against.
//
// Pipeline position: photons -> **baseline cache** -> image (same tracer, same photons, same
// gather rays as the octree; only the irradiance cache differs). Two classic estimators:
//  * KnnPhotonMap (Jensen): photons stored (position, side normal, power) in a nanoflann kd-tree;
//    irradiance = sum of the powers of the k nearest photons whose normal matches the query
//    (cos > 0.7) over pi r^2, r the distance to the k-th neighbour (capped at maxRadius).
//  * PrecomputedIrradianceMap (Christensen 1999): irradiance precomputed with the k-NN estimate
//    at every 4th photon, then a single nearest-neighbour lookup with the same normal check.
// Irradiance is in W/m^2, like the octree cache's.
#pragma once

#include <memory>
#include <vector>

#include <openvdb/openvdb.h>

#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/photons/photon_tracer.h"

namespace vdb_bake {

struct StoredPhoton {
    openvdb::Vec3f position;  ///< world space
    openvdb::Vec3f normal;    ///< unit geometric normal on the side the photon arrived from
    openvdb::Vec3f power;     ///< W
};

/// Traces photons [first, last) exactly like tracePhotons() and stores every hit, in photon
/// order (deterministic at any thread count).
std::vector<StoredPhoton> collectPhotons(const EmbreeScene& rt, const LightSet& lights,
                                         const PhotonOptions& options);

class KnnPhotonMap {
public:
    /// @param k  photons per estimate    @param maxRadius  search radius cap, world units
    KnnPhotonMap(std::vector<StoredPhoton> photons, int k, double maxRadius, double metersPerUnit);
    ~KnnPhotonMap();
    /// Irradiance (W/m^2) at world-space @p p on the side unit @p n points to.
    openvdb::Vec3f irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const;
    const std::vector<StoredPhoton>& photons() const { return mPhotons; }
    size_t memoryBytes() const;

private:
    struct Index;
    std::vector<StoredPhoton> mPhotons;
    std::unique_ptr<Index> mIndex;
    int mK;
    float mMaxRadius2;
    double mInvM2;
};

class PrecomputedIrradianceMap {
public:
    /// Precomputes irradiance at every @p stride-th photon of @p map (in parallel).
    explicit PrecomputedIrradianceMap(const KnnPhotonMap& map, int stride = 4);
    ~PrecomputedIrradianceMap();
    /// Irradiance of the nearest precomputed point whose normal matches @p n (cos > 0.7): a 1-NN
    /// search, widened to the 8 nearest only on a normal mismatch; black when none matches.
    openvdb::Vec3f irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const;
    size_t size() const { return mPoints.size(); }
    size_t memoryBytes() const;

private:
    struct Index;
    std::vector<StoredPhoton> mPoints;  // power holds the precomputed irradiance
    std::unique_ptr<Index> mIndex;
};

/// Render-side adapter: any map with `irradiance(p, n)`.
template <typename Map>
class PhotonMapSource : public IrradianceSource {
public:
    PhotonMapSource(const Map& map, const char* name) : mMap(map), mName(name) {}
    std::unique_ptr<IrradianceLookup> makeLookup() const override {
        struct L : IrradianceLookup {
            explicit L(const Map& m) : map(m) {}
            void lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, openvdb::Vec3f* out,
                             size_t count) override {
                for (size_t i = 0; i < count; ++i) out[i] = map.irradiance(p[i], n[i]);
            }
            const Map& map;
        };
        return std::make_unique<L>(mMap);
    }
    const char* name() const override { return mName; }

private:
    const Map& mMap;
    const char* mName;
};

}  // namespace vdb_bake
