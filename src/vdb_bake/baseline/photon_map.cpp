#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/util/constants.h"

#include <atomic>
#include <chrono>
#include <cmath>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <nanoflann.hpp>

#include "vdb_bake/cache/splat.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

// Not in an anonymous namespace: the maps' Index types (declared in photon_map.h) hold these
// (GCC's -Wsubobject-linkage in a unity build, where this file is included into another).
namespace photon_map_detail {

// nanoflann dataset adaptor over StoredPhoton positions.
struct PhotonCloud {
    const std::vector<StoredPhoton>* pts;
    size_t kdtree_get_point_count() const { return pts->size(); }
    float kdtree_get_pt(size_t i, size_t dim) const { return (*pts)[i].position[int(dim)]; }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
        return false;
    }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PhotonCloud>,
                                                   PhotonCloud, 3, KdTreeIndex>;

// A kd-tree over the positions of a StoredPhoton array (which must outlive it).
struct CloudIndex {
    PhotonCloud cloud;
    KdTree tree;
    explicit CloudIndex(const std::vector<StoredPhoton>& p)
        : cloud{&p}, tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
        tree.buildIndex();
    }
};
}  // namespace photon_map_detail
using photon_map_detail::CloudIndex;
using photon_map_detail::PhotonCloud;

struct KnnPhotonMap::Index : CloudIndex {
    using CloudIndex::CloudIndex;
};
struct PrecomputedIrradianceMap::Index : CloudIndex {
    using CloudIndex::CloudIndex;
};

std::vector<StoredPhoton> collectPhotons(const EmbreeScene& rt, const LightSet& lights,
                                         const PhotonOptions& options, const ProgressFn& progress,
                                         const Interrupter* interrupter) {
    validate(options);
    std::vector<std::vector<StoredPhoton>> batches(photonBatchCount(options));
    const uint64_t total = (options.last ? options.last : options.photons) - options.first;
    std::atomic<uint64_t> done{0};
    forEachPhotonBatch(
        options,
        [&](size_t slot, uint64_t p0, uint64_t p1) {
            auto& out = batches[slot];
            for (uint64_t p = p0; p < p1; ++p)
                tracePhotonPath(rt, lights, options, p,
                                [&](const glm::vec3& x, const glm::vec3& ng, const glm::vec3& dir,
                                    const glm::vec3& power) {
                                    const glm::vec3 side = glm::dot(ng, dir) < 0.f ? ng : -ng;
                                    out.push_back({openvdb::Vec3f(x.x, x.y, x.z),
                                                   openvdb::Vec3f(side.x, side.y, side.z),
                                                   openvdb::Vec3f(power.x, power.y, power.z)});
                                });
            const uint64_t d = done += (p1 - p0);
            if (progress) progress(d, total);
        },
        interrupter);
    size_t stored = 0;
    for (const auto& b : batches) stored += b.size();
    std::vector<StoredPhoton> all;
    all.reserve(stored);
    for (auto& b : batches) {
        all.insert(all.end(), b.begin(), b.end());
        std::vector<StoredPhoton>().swap(b);
    }
    return all;
}

KnnPhotonMap::KnnPhotonMap(std::vector<StoredPhoton> photons, int k, double maxRadius,
                           double metersPerUnit)
    : mPhotons(std::move(photons)),
      mK(k),
      mMaxRadius2(float(maxRadius * maxRadius)),
      mInvM2(1.0 / (metersPerUnit * metersPerUnit)) {
    mIndex = std::make_unique<Index>(mPhotons);
}

KnnPhotonMap::~KnnPhotonMap() = default;

openvdb::Vec3f KnnPhotonMap::irradiance(const openvdb::Vec3f& p, const openvdb::Vec3f& n) const {
    if (mPhotons.empty()) return openvdb::Vec3f(0.f);
    thread_local std::vector<uint32_t> idx;
    thread_local std::vector<float> d2;
    idx.resize(size_t(mK));
    d2.resize(size_t(mK));
    const float q[3] = {p.x(), p.y(), p.z()};
    const size_t found = mIndex->tree.knnSearch(q, size_t(mK), idx.data(), d2.data());
    if (found == 0) return openvdb::Vec3f(0.f);
    // Results are sorted by distance; keep those within the cap.
    size_t used = found;
    while (used > 0 && d2[used - 1] > mMaxRadius2) --used;
    if (used == 0) return openvdb::Vec3f(0.f);
    const float r2 = used == found ? d2[used - 1] : mMaxRadius2;
    openvdb::Vec3d sum(0.0);
    for (size_t i = 0; i < used; ++i) {
        const StoredPhoton& ph = mPhotons[idx[i]];
        if (ph.normal.dot(n) > kNormalMatchCosine) sum += openvdb::Vec3d(ph.power);
    }
    if (!(r2 > 0.f)) return openvdb::Vec3f(0.f);
    return openvdb::Vec3f(sum * (mInvM2 / (kPi * double(r2))));
}

size_t KnnPhotonMap::memoryBytes() const {
    return mPhotons.capacity() * sizeof(StoredPhoton) + mIndex->tree.usedMemory(mIndex->tree);
}

PrecomputedIrradianceMap::PrecomputedIrradianceMap(const KnnPhotonMap& map, int stride) {
    const auto& ph = map.photons();
    const size_t n = (ph.size() + size_t(stride) - 1) / size_t(stride);
    mPoints.resize(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        const StoredPhoton& src = ph[i * size_t(stride)];
        mPoints[i] = {src.position, src.normal, map.irradiance(src.position, src.normal)};
    });
    mIndex = std::make_unique<Index>(mPoints);
}

PrecomputedIrradianceMap::PrecomputedIrradianceMap(std::vector<StoredPhoton> points)
    : mPoints(std::move(points)) {
    mIndex = std::make_unique<Index>(mPoints);
}

PrecomputedIrradianceMap::~PrecomputedIrradianceMap() = default;

void validateKnn(int k) {
    if (k < 1 || k > kMaxKnn)
        throw UsageError(VDB_OPT("knn") ": must be in [1, " + std::to_string(kMaxKnn) + "]");
}

PhotonMapBake bakePhotonMap(const EmbreeScene& rt, const LightSet& lights,
                            const PhotonOptions& options, CacheBackend backend, int k,
                            double maxRadius, const ProgressFn& progress,
                            const Interrupter* interrupter) {
    if (!isPhotonMap(backend))
        throw UsageError("bakePhotonMap: the octree backend is not a photon map");
    validateKnn(k);
    using clock = std::chrono::steady_clock;
    PhotonMapBake b;
    b.backend = backend;
    b.maxRadius = maxRadius > 0.0 ? maxRadius : defaultMaxRadius(rt.scene(), options);
    auto t = clock::now();
    std::vector<StoredPhoton> photons = collectPhotons(rt, lights, options, progress, interrupter);
    b.traceSeconds = std::chrono::duration<double>(clock::now() - t).count();
    b.storedPhotons = photons.size();
    t = clock::now();
    b.knn = std::make_unique<KnnPhotonMap>(std::move(photons), k, b.maxRadius,
                                           rt.scene().metersPerUnit);
    b.buildSeconds = std::chrono::duration<double>(clock::now() - t).count();
    b.peakMapBytes = b.knn->memoryBytes();
    if (backend == CacheBackend::KdTree1nn) {
        t = clock::now();
        b.nn = std::make_unique<PrecomputedIrradianceMap>(*b.knn);
        b.precomputeSeconds = std::chrono::duration<double>(clock::now() - t).count();
        b.peakMapBytes += b.nn->memoryBytes();
        b.knn.reset();  // Christensen's lookups only need the precomputed points
    }
    return b;
}

std::unique_ptr<IrradianceSource> PhotonMapBake::source() const {
    if (nn) return std::make_unique<PhotonMapSource<PrecomputedIrradianceMap>>(*nn, "kdtree-1nn");
    VDB_BAKE_CHECK(knn != nullptr, "photon map bake without a map");
    return std::make_unique<PhotonMapSource<KnnPhotonMap>>(*knn, "kdtree-knn");
}

double defaultMaxRadius(const Scene& scene, const PhotonOptions& options) {
    if (options.radius > 0.0) return 4.0 * options.radius;
    double area = 0.0;
    for (size_t i = 0; i < scene.triangleCount(); ++i)
        area += 0.5 * double(glm::length(scene.geometricNormal(i)));
    return 4.0 * std::sqrt(kPhotonsPerKernel * area / (kPi * double(options.photons)));
}

openvdb::Vec3f PrecomputedIrradianceMap::irradiance(const openvdb::Vec3f& p,
                                                    const openvdb::Vec3f& n) const {
    if (mPoints.empty()) return openvdb::Vec3f(0.f);
    constexpr size_t kCandidates = 8;
    uint32_t idx[kCandidates];
    float d2[kCandidates];
    const float q[3] = {p.x(), p.y(), p.z()};
    // A true 1-NN search first; only when the nearest point is on another surface (normal
    // mismatch, e.g. near a corner) look at the next candidates.
    if (mIndex->tree.knnSearch(q, 1, idx, d2) == 1 &&
        mPoints[idx[0]].normal.dot(n) > kNormalMatchCosine)
        return mPoints[idx[0]].power;
    const size_t found = mIndex->tree.knnSearch(q, kCandidates, idx, d2);
    for (size_t i = 0; i < found; ++i)
        if (mPoints[idx[i]].normal.dot(n) > kNormalMatchCosine) return mPoints[idx[i]].power;
    return openvdb::Vec3f(0.f);
}

size_t PrecomputedIrradianceMap::memoryBytes() const {
    return mPoints.capacity() * sizeof(StoredPhoton) + mIndex->tree.usedMemory(mIndex->tree);
}

}  // namespace vdb_bake
