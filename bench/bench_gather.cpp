// Raw Embree rtcIntersect1 throughput on final-gather rays vs the same rays with the cache
// lookups of a final gather (batched per primary hit), single thread. Cornell box, resolution
// 256, 1e6 photons; rays from the primary hits of the main camera at 128x128, 64 per hit.
#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "bench_paths.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

constexpr int kGatherRays = 64;

struct Fixture {
    Scene scene;
    std::unique_ptr<OctreeCache> cache;
    std::unique_ptr<EmbreeScene> rt;
    std::vector<glm::vec3> org, dir;  // kGatherRays consecutive rays share a primary hit
    Fixture() {
        scene = loadScene(benchCornellScenePath());
        VoxelizeOptions vo;
        vo.resolution = 256;
        cache = std::make_unique<OctreeCache>(voxelize(scene, vo));
        PhotonOptions po;
        bakePhotons(scene, *cache, po);
        rt = std::make_unique<EmbreeScene>(scene);
        const Camera& cam = *scene.findCamera("main");
        const glm::vec3 f = glm::normalize(cam.target - cam.eye);
        const glm::vec3 r = glm::normalize(glm::cross(f, cam.up)), u = glm::cross(r, f);
        const float t = std::tan(glm::radians(cam.fovDegrees) * 0.5f);
        const int W = 128;
        Rng rng(9, 0);
        for (int y = 0; y < W; ++y)
            for (int x = 0; x < W; ++x) {
                const glm::vec3 d = glm::normalize(f + (2 * (x + 0.5f) / W - 1) * t * r +
                                                   (1 - 2 * (y + 0.5f) / W) * t * u);
                Hit h = rt->intersect(cam.eye, d);
                if (!h.valid()) continue;
                glm::vec3 n = rt->normal(h.triangle);
                if (glm::dot(n, d) > 0) n = -n;
                const glm::vec3 o = cam.eye + h.t * d + rt->epsilon() * n;
                for (int g = 0; g < kGatherRays; ++g) {
                    org.push_back(o);
                    dir.push_back(sampleCosineHemisphere(n, rng.uniform(), rng.uniform()));
                }
            }
    }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

void BM_EmbreeRawGatherRays(benchmark::State& state) {
    Fixture& f = fixture();
    size_t hits = 0;
    for (auto _ : state)
        for (size_t i = 0; i < f.org.size(); ++i) hits += f.rt->intersect(f.org[i], f.dir[i]).valid();
    benchmark::DoNotOptimize(hits);
    state.counters["rays_per_s"] = benchmark::Counter(double(f.org.size()) * state.iterations(),
                                                      benchmark::Counter::kIsRate);
}

void BM_GatherRaysWithCacheLookups(benchmark::State& state) {
    Fixture& f = fixture();
    CacheQuery q(*f.cache);
    std::vector<openvdb::Vec3f> P(kGatherRays), N(kGatherRays), E(kGatherRays);
    openvdb::Vec3f sum(0.f);
    for (auto _ : state)
        for (size_t i = 0; i < f.org.size(); i += kGatherRays) {
            size_t n = 0;
            for (size_t g = i; g < i + kGatherRays; ++g) {
                const Hit h = f.rt->intersect(f.org[g], f.dir[g]);
                if (!h.valid()) continue;
                const glm::vec3 x = f.org[g] + h.t * f.dir[g];
                glm::vec3 nn = f.rt->normal(h.triangle);
                if (glm::dot(nn, f.dir[g]) > 0) nn = -nn;
                P[n] = openvdb::Vec3f(x.x, x.y, x.z);
                N[n] = openvdb::Vec3f(nn.x, nn.y, nn.z);
                q.prefetch(P[n]);  // as the renderer does
                ++n;
            }
            q.lookupBatch(P.data(), N.data(), E.data(), n);
            for (size_t k = 0; k < n; ++k) sum += E[k];
        }
    benchmark::DoNotOptimize(sum);
    state.counters["rays_per_s"] = benchmark::Counter(double(f.org.size()) * state.iterations(),
                                                      benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_EmbreeRawGatherRays)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_GatherRaysWithCacheLookups)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
