// Writing and reading a cache file (issue #21): saveCache and loadCache of the 200k-triangle
// procedural scene voxelized at resolution 512 (VDB_BAKE_BENCH_RESOLUTION overrides it), with
// its albedo (so the display grids are written, as `vdb_bake voxelize` does). Reports the file's
// bytes per second and the resident memory the call adds at its peak (Linux: the high-water
// mark is reset through /proc/self/clear_refs before each call), next to the cache's own size.
// Wall-clock time (UseRealTime): the write serializes leaves on every thread.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "procedural.h"
#include "vdb_bake/vdbio/cache_io.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;

namespace {

int resolution() {
    const char* e = std::getenv("VDB_BAKE_BENCH_RESOLUTION");
    return e ? std::atoi(e) : 512;
}

OctreeCache voxelizeScene(std::vector<openvdb::Vec3f>& albedo) {
    initOpenVdb();
    const Scene scene = bench::displacedSpheres(200000);
    VoxelizeOptions opt;
    opt.resolution = resolution();
    return voxelize(scene, opt, nullptr, &albedo);
}

struct Fixture {
    std::vector<openvdb::Vec3f> albedo;
    OctreeCache cache = voxelizeScene(albedo);
    std::string path = (std::filesystem::temp_directory_path() / "vdb_bake_bench_cache_io.vdb").string();
    ~Fixture() { std::filesystem::remove(path); }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

// VmRSS or VmHWM of this process, bytes (0 where /proc is missing).
double procStatus(const char* key) {
    std::ifstream in("/proc/self/status");
    std::string k;
    double kib = 0.0;
    while (in >> k) {
        if (k == key) {
            in >> kib;
            return kib * 1024.0;
        }
        in.ignore(1 << 20, '\n');
    }
    return 0.0;
}

void resetPeak() { std::ofstream("/proc/self/clear_refs") << "5"; }

void BM_SaveCache(benchmark::State& state) {
    Fixture& f = fixture();
    CacheWriteOptions opt;
    opt.clusterAlbedo = &f.albedo;
    double growth = 0.0;
    for (auto _ : state) {
        resetPeak();
        const double before = procStatus("VmRSS:");
        saveCache(f.cache, f.path, opt);
        growth = std::max(growth, procStatus("VmHWM:") - before);
    }
    const double bytes = double(std::filesystem::file_size(f.path));
    state.SetBytesProcessed(int64_t(bytes) * int64_t(state.iterations()));
    state.counters["file_MiB"] = bytes / 1048576.0;
    state.counters["cache_MiB"] = double(f.cache.memoryBytes()) / 1048576.0;
    state.counters["rss_growth_MiB"] = growth / 1048576.0;
}

void BM_LoadCache(benchmark::State& state) {
    Fixture& f = fixture();
    if (!std::filesystem::exists(f.path)) {
        CacheWriteOptions opt;
        opt.clusterAlbedo = &f.albedo;
        saveCache(f.cache, f.path, opt);
    }
    double growth = 0.0, cacheBytes = 0.0;
    for (auto _ : state) {
        resetPeak();
        const double before = procStatus("VmRSS:");
        OctreeCache c = loadCache(f.path);
        growth = std::max(growth, procStatus("VmHWM:") - before);
        cacheBytes = double(c.memoryBytes());
        benchmark::DoNotOptimize(c.clusterCount());
    }
    const double bytes = double(std::filesystem::file_size(f.path));
    state.SetBytesProcessed(int64_t(bytes) * int64_t(state.iterations()));
    state.counters["file_MiB"] = bytes / 1048576.0;
    state.counters["cache_MiB"] = cacheBytes / 1048576.0;
    state.counters["rss_growth_MiB"] = growth / 1048576.0;
}

}  // namespace

BENCHMARK(BM_SaveCache)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_LoadCache)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK_MAIN();
