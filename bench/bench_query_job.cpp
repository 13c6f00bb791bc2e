// The batched query of the Python module (pipeline/query_job.h, Cache.query) against the C++
// batched lookup it is built on (CacheQuery::lookupBatch), over the same million points: the
// Cornell box baked with the bake defaults (resolution 256, 1e6 photons), points from real ray
// hits (primary hits of the main camera at 1024x1024 jittered pixels, then 4 cosine gather-ray
// hits each, the first 10^6 of those, shuffled: no coherence between consecutive points).
//
// Also writes the cache, the points and the C++ answers to VDB_BAKE_BENCH_QUERY_DIR (default
// ./bench_query_job) for bench/python_query.py, which times Cache.query on the same points and
// checks that it returns the same irradiance (docs/BENCHMARKS.md, "Python query").
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "bench_paths.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/query_job.h"
#include "vdb_bake/pipeline/save_bake_job.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/util/random.h"

using namespace vdb_bake;

namespace {

constexpr size_t kPoints = 1000000;

struct Fixture {
    Scene scene;
    BakeJobResult bake;
    std::vector<openvdb::Vec3f> p, n, reference;
    Fixture() {
        scene = loadSceneJob(benchCornellScenePath());
        BakeJobOptions o;  // the bake defaults: resolution 256, 1e6 photons, seed 1
        o.keepAlbedo = true;
        bake = bakeJob(scene, o);
        EmbreeScene rt(scene);
        const Camera& cam = *scene.findCamera("main");
        const glm::vec3 f = glm::normalize(cam.target - cam.eye);
        const glm::vec3 r = glm::normalize(glm::cross(f, cam.up)), u = glm::cross(r, f);
        const float t = std::tan(glm::radians(cam.fovDegrees) * 0.5f);
        const int W = 1024;
        Rng rng(5, 0);
        auto facing = [&](uint32_t tri, const glm::vec3& d) {
            glm::vec3 nn = rt.normal(tri);
            return glm::dot(nn, d) < 0 ? nn : -nn;
        };
        for (int y = 0; y < W && p.size() < kPoints; ++y)
            for (int x = 0; x < W && p.size() < kPoints; ++x) {
                const glm::vec3 d = glm::normalize(f + (2 * (x + rng.uniform()) / W - 1) * t * r +
                                                   (1 - 2 * (y + rng.uniform()) / W) * t * u);
                Hit h = rt.intersect(cam.eye, d);
                if (!h.valid()) continue;
                const glm::vec3 hp = cam.eye + h.t * d, hn = facing(h.triangle, d);
                for (int g = 0; g < 4 && p.size() < kPoints; ++g) {
                    const glm::vec3 gd = sampleCosineHemisphere(hn, rng.uniform(), rng.uniform());
                    Hit gh = rt.intersect(hp + rt.epsilon() * hn, gd);
                    if (!gh.valid()) continue;
                    const glm::vec3 gp = hp + rt.epsilon() * hn + gh.t * gd, gn = facing(gh.triangle, gd);
                    p.emplace_back(gp.x, gp.y, gp.z);
                    n.emplace_back(gn.x, gn.y, gn.z);
                }
            }
        std::vector<size_t> order(p.size());
        for (size_t i = 0; i < order.size(); ++i) order[i] = i;
        std::shuffle(order.begin(), order.end(), std::mt19937(3));
        std::vector<openvdb::Vec3f> sp(p.size()), sn(n.size());
        for (size_t i = 0; i < order.size(); ++i) sp[i] = p[order[i]], sn[i] = n[order[i]];
        p.swap(sp);
        n.swap(sn);
        reference.resize(p.size());
        CacheQuery q(*bake.cache);
        for (size_t i = 0; i < p.size(); ++i) reference[i] = q.lookup(p[i], n[i]);
        write();
    }
    void write() const {
        const char* env = std::getenv("VDB_BAKE_BENCH_QUERY_DIR");
        const std::filesystem::path dir = env ? env : "bench_query_job";
        std::filesystem::create_directories(dir);
        saveBakeJob(bake, (dir / "cornell.vdb").string());
        auto put = [&](const char* name, const std::vector<openvdb::Vec3f>& v) {
            std::ofstream(dir / name, std::ios::binary)
                .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(v[0])));
        };
        put("points.f32", p);
        put("normals.f32", n);
        put("irradiance.f32", reference);
        std::ofstream(dir / "scene.txt") << benchCornellScenePath() << "\n";
    }
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

void check(benchmark::State& state, const std::vector<openvdb::Vec3f>& out) {
    if (out != fixture().reference) state.SkipWithError("answers differ from the single lookups");
    size_t black = 0;
    for (const auto& e : out) black += (e[0] + e[1] + e[2] == 0.f);
    state.counters["points"] = double(out.size());
    state.counters["black_fraction"] = double(black) / double(out.size());
    state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(out.size()));  // points/s
}

// The C++ batched lookup on one thread, in the query job's chunks.
void BM_LookupBatchMillion(benchmark::State& state) {
    Fixture& f = fixture();
    std::vector<openvdb::Vec3f> out(f.p.size());
    CacheQuery q(*f.bake.cache);
    for (auto _ : state) {
        for (size_t first = 0; first < f.p.size(); first += kQueryChunk)
            q.lookupBatch(f.p.data() + first, f.n.data() + first, out.data() + first,
                          std::min(kQueryChunk, f.p.size() - first));
        benchmark::ClobberMemory();
    }
    check(state, out);
}

// queryJob (what Cache.query runs) on state.range(0) threads.
void BM_QueryJobMillion(benchmark::State& state) {
    Fixture& f = fixture();
    std::vector<openvdb::Vec3f> out(f.p.size());
    JobContext c;
    c.threads = int(state.range(0));
    for (auto _ : state) {
        queryJob(f.bake, f.p.data(), f.n.data(), nullptr, out.data(), f.p.size(), {}, c);
        benchmark::ClobberMemory();
    }
    check(state, out);
}

}  // namespace

BENCHMARK(BM_LookupBatchMillion)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_QueryJobMillion)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
