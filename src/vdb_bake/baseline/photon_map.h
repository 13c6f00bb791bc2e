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

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/backend.h"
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
                                         const PhotonOptions& options,
                                         const ProgressFn& progress = {},
                                         const Interrupter* interrupter = nullptr);

/// The k-NN search radius cap used unless one is given: 4x the footprint radius the octree
/// bake would use for the same photons (options.radius, else the automatic rule's h), world
/// units.
double defaultMaxRadius(const Scene& scene, const PhotonOptions& options);

/// The index type of the maps' kd-trees (nanoflann's AccessorType): their index array holds one
/// per point.
using KdTreeIndex = uint32_t;

class KnnPhotonMap {
public:
    /// @param k  photons per estimate    @param maxRadius  search radius cap, world units
    KnnPhotonMap(std::vector<StoredPhoton> photons, int k, double maxRadius, double metersPerUnit);
    ~KnnPhotonMap();
    /// Irradiance (W/m^2) at world-space @p p on the side unit @p n points to.
    openvdb::Vec3f irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const;
    const std::vector<StoredPhoton>& photons() const { return mPhotons; }
    int k() const { return mK; }
    size_t memoryBytes() const;

private:
    struct Index;
    std::vector<StoredPhoton> mPhotons;
    std::unique_ptr<Index> mIndex;
    int mK;
    float mMaxRadius2;
    double mInvM2;
};

/// PrecomputedIrradianceMap's default: irradiance precomputed at every 4th photon.
inline constexpr int kPrecomputeStride = 4;

class PrecomputedIrradianceMap {
public:
    /// Precomputes irradiance at every @p stride-th photon of @p map (in parallel).
    explicit PrecomputedIrradianceMap(const KnnPhotonMap& map, int stride = kPrecomputeStride);
    /// From already computed points (a saved bake): `power` holds irradiance in W/m^2.
    explicit PrecomputedIrradianceMap(std::vector<StoredPhoton> points);
    ~PrecomputedIrradianceMap();
    /// Irradiance of the nearest precomputed point whose normal matches @p n (cos > 0.7): a 1-NN
    /// search, widened to the 8 nearest only on a normal mismatch; black when none matches.
    openvdb::Vec3f irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const;
    size_t size() const { return mPoints.size(); }
    const std::vector<StoredPhoton>& points() const { return mPoints; }
    size_t memoryBytes() const;

private:
    struct Index;
    std::vector<StoredPhoton> mPoints;  // power holds the precomputed irradiance
    std::unique_ptr<Index> mIndex;
};

/// A kd-tree photon-map bake in memory: `bake --cache-backend kdtree-knn|kdtree-1nn`, and the
/// baseline of bench/compare. The paper's photon pass for a kd-tree map: trace and store the
/// photons, build the tree, and (kdtree-1nn) precompute irradiance at every 4th photon.
struct PhotonMapBake {
    CacheBackend backend = CacheBackend::KdTreeKnn;  ///< a photon-map backend
    std::unique_ptr<KnnPhotonMap> knn;               ///< kdtree-knn (freed after a 1nn precompute)
    std::unique_ptr<PrecomputedIrradianceMap> nn;    ///< kdtree-1nn
    size_t storedPhotons = 0;
    double maxRadius = 0.0;  ///< k-NN radius cap, world units
    double traceSeconds = 0.0, buildSeconds = 0.0, precomputeSeconds = 0.0;
    size_t peakMapBytes = 0;  ///< photons + tree (+ precomputed points) at their largest

    /// The map the renderer queries; the bake must outlive it.
    std::unique_ptr<IrradianceSource> source() const;
};

/// Photons per k-NN estimate when none is given, and the most a caller may ask for.
inline constexpr int kDefaultKnn = 50;
inline constexpr int kMaxKnn = 100000;
/// Throws UsageError naming the option `knn` unless 1 <= @p k <= kMaxKnn.
void validateKnn(int k);

/// @param maxRadius  k-NN radius cap, world units; 0 = defaultMaxRadius()
PhotonMapBake bakePhotonMap(const EmbreeScene& rt, const LightSet& lights,
                            const PhotonOptions& options, CacheBackend backend, int k,
                            double maxRadius = 0.0, const ProgressFn& progress = {},
                            const Interrupter* interrupter = nullptr);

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
