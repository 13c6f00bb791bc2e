// Photon pass throughput (trace + splat) on the Cornell box at resolution 256, with a copy of the
// sums per thread (the default) and with one shared accumulator (bake --accumulator shared);
// the tracing alone (no buffer, no splat), so trace and splat can be told apart (issue #33); and
// the pass on bench/procedural.h's 10-unit box of spheres (open at the front), a sparser interior.
#include <benchmark/benchmark.h>

#include <atomic>

#include "bench_paths.h"
#include "procedural.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

static void BM_TraceSplatCornell(benchmark::State& state) {
    static Scene scene = loadScene(benchCornellScenePath());
    VoxelizeOptions vo;
    vo.resolution = 256;
    static OctreeCache cache = voxelize(scene, vo);
    static LightSet lights(scene);
    static EmbreeScene rt(scene);
    PhotonOptions po;
    po.photons = uint64_t(state.range(0));
    po.accumulator = state.range(1) ? AccumulatorMode::Shared : AccumulatorMode::PerThread;
    state.SetLabel(state.range(1) ? "shared accumulator" : "per-thread accumulators");
    PhotonStats st;
    for (auto _ : state) {
        PhotonAccumulator acc = tracePhotons(rt, lights, cache, po, &st);
        benchmark::DoNotOptimize(acc.clusters());
    }
    state.counters["photons_per_s"] = benchmark::Counter(double(po.photons) * state.iterations(),
                                                         benchmark::Counter::kIsRate);
    state.counters["hits_per_photon"] = double(st.hits) / double(st.emitted);
}
BENCHMARK(BM_TraceSplatCornell)->Args({1000000, 0})->Args({1000000, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_TraceOnlyCornell(benchmark::State& state) {
    static Scene scene = loadScene(benchCornellScenePath());
    static LightSet lights(scene);
    static EmbreeScene rt(scene);
    PhotonOptions po;
    po.photons = uint64_t(state.range(0));
    std::atomic<uint64_t> hits{0};
    for (auto _ : state) {
        forEachPhotonBatch(po, [&](size_t, uint64_t p0, uint64_t p1) {
            uint64_t local = 0;
            for (uint64_t p = p0; p < p1; ++p)
                tracePhotonPath(rt, lights, po, p,
                                [&](const glm::vec3&, const glm::vec3&, const glm::vec3&,
                                    const glm::vec3&) { ++local; });
            hits += local;
        });
    }
    benchmark::DoNotOptimize(hits.load());
    state.counters["photons_per_s"] = benchmark::Counter(double(po.photons) * state.iterations(),
                                                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TraceOnlyCornell)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

// The 10-unit box (open at the front) of 18 displaced spheres (bench/procedural.h, 20k
// triangles) at resolution 256: photons spread over ~800 units^2 of surface.
static void BM_TraceSplatSpheres(benchmark::State& state) {
    static Scene scene = bench::displacedSpheres(20000);
    VoxelizeOptions vo;
    vo.resolution = 256;
    static OctreeCache cache = voxelize(scene, vo);
    static LightSet lights(scene);
    static EmbreeScene rt(scene);
    PhotonOptions po;
    po.photons = uint64_t(state.range(0));
    PhotonStats st;
    for (auto _ : state) {
        PhotonAccumulator acc = tracePhotons(rt, lights, cache, po, &st);
        benchmark::DoNotOptimize(acc.clusters());
    }
    state.counters["photons_per_s"] = benchmark::Counter(double(po.photons) * state.iterations(),
                                                         benchmark::Counter::kIsRate);
    state.counters["hits_per_photon"] = double(st.hits) / double(st.emitted);
    state.counters["receivers_per_hit"] = double(st.receivers) / double(st.hits);
}
BENCHMARK(BM_TraceSplatSpheres)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
