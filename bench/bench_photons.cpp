// Photon pass throughput (trace + splat) on the Cornell box at resolution 256, with a copy of the
// sums per thread (the default) and with one shared accumulator (bake --accumulator shared).
#include <benchmark/benchmark.h>

#include "bench_paths.h"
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
BENCHMARK_MAIN();
