// Cache query cost on the Cornell box (resolution 256, 1e6 photons, the bake defaults), over
// points from real ray hits: primary hits of the main camera and hits of cosine-distributed
// gather rays from those points. Not a grid sweep. The filtered lookups (filtered_query.h,
// render --filter trilinear|mip) are measured on the same points, MIP levels 1-7 built once.
#include <algorithm>
#include <random>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "bench_paths.h"
#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/cache/filtered_query.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

struct QueryPoint {
    openvdb::Vec3f p, n;
    float footprint = 0.f;  ///< gather hits: gatherFootprint at 64 gather rays, world units
};

struct Fixture {
    Scene scene;
    std::unique_ptr<OctreeCache> cache;
    std::vector<QueryPoint> primary, gather;
    std::unique_ptr<KnnPhotonMap> knn;
    std::unique_ptr<PrecomputedIrradianceMap> nn;
    Fixture() {
        scene = loadScene(benchCornellScenePath());
        VoxelizeOptions vo;
        vo.resolution = 256;
        cache = std::make_unique<OctreeCache>(voxelize(scene, vo));
        PhotonOptions po;
        po.photons = 1000000;
        bakePhotons(scene, *cache, po);
        EmbreeScene rt(scene);
        {
            // The kd-tree baselines over the same photons (k = 50, radius cap 4x the octree's h).
            LightSet lights(scene);
            knn = std::make_unique<KnnPhotonMap>(collectPhotons(rt, lights, po), 50,
                                                 4.0 * (cache->info.radius + 0.5 * cache->voxelSize()),
                                                 scene.metersPerUnit);
            nn = std::make_unique<PrecomputedIrradianceMap>(*knn);
        }
        const Camera& cam = *scene.findCamera("main");
        const glm::vec3 f = glm::normalize(cam.target - cam.eye);
        const glm::vec3 r = glm::normalize(glm::cross(f, cam.up)), u = glm::cross(r, f);
        const float t = std::tan(glm::radians(cam.fovDegrees) * 0.5f);
        const int W = 256;
        Rng rng(5, 0);
        auto facing = [&](uint32_t tri, const glm::vec3& d) {
            glm::vec3 n = rt.normal(tri);
            return glm::dot(n, d) < 0 ? n : -n;
        };
        for (int y = 0; y < W; ++y)
            for (int x = 0; x < W; ++x) {
                const glm::vec3 d = glm::normalize(f + (2 * (x + 0.5f) / W - 1) * t * r +
                                                   (1 - 2 * (y + 0.5f) / W) * t * u);
                Hit h = rt.intersect(cam.eye, d);
                if (!h.valid()) continue;
                const glm::vec3 p = cam.eye + h.t * d, n = facing(h.triangle, d);
                primary.push_back({openvdb::Vec3f(p.x, p.y, p.z), openvdb::Vec3f(n.x, n.y, n.z)});
                for (int g = 0; g < 4; ++g) {
                    const glm::vec3 gd = sampleCosineHemisphere(n, rng.uniform(), rng.uniform());
                    Hit gh = rt.intersect(p + rt.epsilon() * n, gd);
                    if (!gh.valid()) continue;
                    const glm::vec3 gp = p + rt.epsilon() * n + gh.t * gd, gn = facing(gh.triangle, gd);
                    gather.push_back({openvdb::Vec3f(gp.x, gp.y, gp.z), openvdb::Vec3f(gn.x, gn.y, gn.z),
                                      gatherFootprint(gh.t, glm::dot(gd, n), 64)});
                }
            }
    }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

// Gather hits in a fixed random order: no coherence between consecutive queries.
const std::vector<QueryPoint>& shuffledGather() {
    static const std::vector<QueryPoint> v = [] {
        auto g = fixture().gather;
        std::shuffle(g.begin(), g.end(), std::mt19937(3));
        return g;
    }();
    return v;
}

void runQueries(benchmark::State& state, const std::vector<QueryPoint>& pts) {
    CacheQuery q(*fixture().cache);
    size_t i = 0, black = 0;
    openvdb::Vec3f sum(0.f);
    for (auto _ : state) {
        const QueryPoint& qp = pts[i];
        const openvdb::Vec3f e = q.lookup(qp.p, qp.n);
        sum += e;
        black += (e[0] + e[1] + e[2] == 0.f);
        if (++i == pts.size()) i = 0;
    }
    benchmark::DoNotOptimize(sum);
    state.counters["points"] = double(pts.size());
    state.counters["black_fraction"] = double(black) / double(state.iterations());
}

void BM_QueryPrimaryHits(benchmark::State& state) { runQueries(state, fixture().primary); }

void BM_QueryGatherHits(benchmark::State& state) { runQueries(state, fixture().gather); }

void BM_QueryGatherHitsShuffled(benchmark::State& state) {
    const std::vector<QueryPoint>& shuffled = shuffledGather();
    runQueries(state, shuffled);
}

// Batched lookups of 64 consecutive points (one final-gather's worth), the way the renderer
// asks; time per point.
void runBatched(benchmark::State& state, const std::vector<QueryPoint>& pts) {
    CacheQuery q(*fixture().cache);
    constexpr size_t kBatch = 64;
    std::vector<openvdb::Vec3f> P, N, out(kBatch);
    for (const auto& qp : pts) P.push_back(qp.p), N.push_back(qp.n);
    size_t i = 0;
    openvdb::Vec3f sum(0.f);
    for (auto _ : state) {
        if (i + kBatch > pts.size()) i = 0;
        q.lookupBatch(P.data() + i, N.data() + i, out.data(), kBatch);
        for (const auto& e : out) sum += e;
        i += kBatch;
    }
    benchmark::DoNotOptimize(sum);
    state.SetItemsProcessed(int64_t(state.iterations() * kBatch));
    state.counters["ns_per_query"] = benchmark::Counter(double(state.iterations() * kBatch),
                                                        benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_QueryBatch64GatherHits(benchmark::State& state) { runBatched(state, fixture().gather); }
void BM_QueryBatch64GatherHitsShuffled(benchmark::State& state) {
    const std::vector<QueryPoint>& shuffled = shuffledGather();
    runBatched(state, shuffled);
}

// The kd-tree baselines on the same shuffled gather hits.
template <typename Map>
void runMap(benchmark::State& state, const Map& map) {
    const std::vector<QueryPoint>& shuffled = shuffledGather();
    size_t i = 0;
    openvdb::Vec3f sum(0.f);
    for (auto _ : state) {
        sum += map.irradiance(shuffled[i].p, shuffled[i].n);
        if (++i == shuffled.size()) i = 0;
    }
    benchmark::DoNotOptimize(sum);
    state.counters["photons"] = double(fixture().knn->photons().size());
}
void BM_KdTree1nnGatherHitsShuffled(benchmark::State& state) { runMap(state, *fixture().nn); }
void BM_KdTreeKnn50GatherHitsShuffled(benchmark::State& state) { runMap(state, *fixture().knn); }

// Breakdown: only the tree descent (accessor probe of the index grid), no cluster access.
void BM_ProbeOnlyGatherHitsShuffled(benchmark::State& state) {
    const std::vector<QueryPoint>& shuffled = shuffledGather();
    const OctreeCache& c = *fixture().cache;
    auto acc = c.indexGrid().getConstAccessor();
    const openvdb::math::Transform& xf = c.transform();
    std::vector<openvdb::Coord> coords;
    for (const auto& qp : shuffled) coords.push_back(xf.worldToIndexCellCentered(openvdb::Vec3d(qp.p)));
    size_t i = 0;
    int64_t sum = 0;
    for (auto _ : state) {
        int32_t v;
        acc.probeValue(coords[i], v);
        sum += v;
        if (++i == coords.size()) i = 0;
    }
    benchmark::DoNotOptimize(sum);
}

// Filtered lookups. The levels are built on first use (they do not change the level-0 path).
const OctreeCache& mipCache() {
    static const OctreeCache& c = [] () -> const OctreeCache& {
        buildMipLevels(*fixture().cache, maxMipLevels(256));
        return *fixture().cache;
    }();
    return c;
}

// @p mip: quadrilinear by each hit's footprint; else trilinear at level 0. Time per lookup.
void runFiltered(benchmark::State& state, const std::vector<QueryPoint>& pts, bool mip) {
    FilteredQuery q(mipCache());
    size_t i = 0, black = 0;
    openvdb::Vec3f sum(0.f);
    for (auto _ : state) {
        const QueryPoint& qp = pts[i];
        openvdb::Vec3f e;
        if (mip) e = q.lookup(qp.p, qp.n, qp.footprint);
        else q.trilinear(0, qp.p, qp.n, e);
        sum += e;
        black += (e[0] + e[1] + e[2] == 0.f);
        if (++i == pts.size()) i = 0;
    }
    benchmark::DoNotOptimize(sum);
    state.counters["black_fraction"] = double(black) / double(state.iterations());
    if (mip) state.counters["mean_level"] = q.levelSum() / double(std::max<uint64_t>(q.levelLookups(), 1));
}

void BM_FilteredTrilinearGatherHits(benchmark::State& state) { runFiltered(state, fixture().gather, false); }
void BM_FilteredTrilinearGatherHitsShuffled(benchmark::State& state) {
    runFiltered(state, shuffledGather(), false);
}
void BM_FilteredMipGatherHits(benchmark::State& state) { runFiltered(state, fixture().gather, true); }
void BM_FilteredMipGatherHitsShuffled(benchmark::State& state) { runFiltered(state, shuffledGather(), true); }

// Batches of 64 consecutive points, as the renderer asks (lookupFiltered); time per point.
void runFilteredBatched(benchmark::State& state, const std::vector<QueryPoint>& pts, bool mip) {
    FilteredQuery q(mipCache());
    constexpr size_t kBatch = 64;
    std::vector<openvdb::Vec3f> P, N, out(kBatch);
    std::vector<float> W;
    for (const auto& qp : pts) P.push_back(qp.p), N.push_back(qp.n), W.push_back(qp.footprint);
    size_t i = 0;
    openvdb::Vec3f sum(0.f);
    for (auto _ : state) {
        if (i + kBatch > pts.size()) i = 0;
        q.lookupBatch(P.data() + i, N.data() + i, mip ? W.data() + i : nullptr, out.data(), kBatch);
        for (const auto& e : out) sum += e;
        i += kBatch;
    }
    benchmark::DoNotOptimize(sum);
    state.counters["ns_per_query"] = benchmark::Counter(double(state.iterations() * kBatch),
                                                        benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
void BM_FilteredTrilinearBatch64GatherHitsShuffled(benchmark::State& state) {
    runFilteredBatched(state, shuffledGather(), false);
}
void BM_FilteredMipBatch64GatherHitsShuffled(benchmark::State& state) {
    runFilteredBatched(state, shuffledGather(), true);
}

// Building the 7 MIP levels of the 256^3 Cornell bake (what bake --mip-levels 7 adds).
void BM_BuildMipLevels(benchmark::State& state) {
    const OctreeCache& c = *fixture().cache;
    for (auto _ : state) {
        OctreeCache level = downsample(c);
        for (int l = 2; l <= 7; ++l) level = downsample(level);
        benchmark::DoNotOptimize(level.voxelCount());
    }
    state.counters["level0_voxels"] = double(c.voxelCount());
}

}  // namespace

BENCHMARK(BM_ProbeOnlyGatherHitsShuffled);
BENCHMARK(BM_QueryPrimaryHits);
BENCHMARK(BM_QueryGatherHits);
BENCHMARK(BM_QueryGatherHitsShuffled);
BENCHMARK(BM_QueryBatch64GatherHits);
BENCHMARK(BM_QueryBatch64GatherHitsShuffled);
BENCHMARK(BM_KdTree1nnGatherHitsShuffled);
BENCHMARK(BM_KdTreeKnn50GatherHitsShuffled);
BENCHMARK(BM_FilteredTrilinearGatherHits);
BENCHMARK(BM_FilteredTrilinearGatherHitsShuffled);
BENCHMARK(BM_FilteredMipGatherHits);
BENCHMARK(BM_FilteredMipGatherHitsShuffled);
BENCHMARK(BM_FilteredTrilinearBatch64GatherHitsShuffled);
BENCHMARK(BM_FilteredMipBatch64GatherHitsShuffled);
BENCHMARK(BM_BuildMipLevels)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
