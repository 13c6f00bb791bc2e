// vdb_bake_compare: the paper's comparison (its Fig. 1) measured side by side in one run.
//
// Octree texture vs kd-tree photon maps (Jensen k-NN, Christensen precomputed 1-NN) over the
// same photons, the same camera and the same gather rays; only the irradiance cache differs.
// Stages: photon tracing, storing (splat vs append), build (voxelize vs kd-tree), precompute,
// direct visualization, final gather; single-thread query cost on real gather hits (Cornell box
// and a 200k-triangle scene); raw Embree throughput on the gather rays vs the gather with
// lookups; peak RSS vs photon count (each bake in a forked child, so the figure is that bake's
// own); thread scaling; and relative RMSE at equal time against a long path-traced reference.
// Prints a table and the targets of issue #5; --json F writes the same figures with stable keys.
// Run through bench/compare, which builds Release first. See docs/BENCHMARKS.md.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdarg>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "bench_paths.h"
#include "image_metrics.h"
#include "procedural.h"
#include "vdb_bake/baseline/photon_map.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/cache/query.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/render/render.h"
#include "vdb_bake/cache/octree_source.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/random.h"
#include "vdb_bake/version.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;
using Clock = std::chrono::steady_clock;
using json = nlohmann::ordered_json;

namespace {

double since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

template <typename F>
double timed(F&& f) {
    const auto t = Clock::now();
    f();
    return since(t);
}

struct Args {
    std::string scene = benchCornellScenePath();
    int resolution = 256;
    double photons = 1e6;
    int width = 256, height = 256, spp = 2, gatherRays = 64, knn = 50;
    bool bigScene = true;
    std::vector<double> rssPhotons{1e6, 1e7};
    int refSize = 96, refSpp = 2048, qualitySpp = 4;
    std::string jsonPath;
    bool quick = false;
    bool rssOnly = false;
    std::string rssBackend = "both";
};

void log(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
void log(const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    std::vfprintf(stderr, fmt, ap);
    va_end(ap);
    std::fflush(stderr);
}

// ---------------------------------------------------------------------------------------------
// Peak RSS of one bake, in a forked child (run before this process starts any TBB worker, so
// the fork is safe). The child reports nothing but its exit status; wait4 gives its ru_maxrss.
struct RssResult {
    double photons = 0;
    std::string backend;
    uint64_t peakRssBytes = 0;
    double seconds = 0;
    bool ok = false;
};

RssResult rssOfBake(const Args& a, const std::string& backend, double photons) {
    RssResult r;
    r.photons = photons;
    r.backend = backend;
    const auto t = Clock::now();
    const pid_t pid = ::fork();
    if (pid < 0) return r;
    if (pid == 0) {
        int code = 0;
        try {
            // The bake job the CLI runs, without writing a file.
            BakeJobOptions o;
            o.backend = parseCacheBackend(backend);
            o.photons.photons = uint64_t(photons);
            // Each backend's own options only: the job refuses the others' (the octree's grid
            // with a kd-tree, k with the octree), and a refused child measured nothing.
            if (o.backend == CacheBackend::Octree)
                o.voxelize.grid.resolution = a.resolution;
            else
                o.knn = a.knn;
            BakeJobResult b = bakeJob(a.scene, o);
            if (b.cache) (void)CacheQuery(*b.cache);  // the query tables a render would build
        } catch (const std::exception& e) {
            std::fprintf(stderr, "rss child (%s, %g photons): %s\n", backend.c_str(), photons,
                         e.what());
            code = 1;
        }
        std::fflush(nullptr);
        ::_exit(code);
    }
    int status = 0;
    struct rusage ru {};
    if (::wait4(pid, &status, 0, &ru) == pid && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        r.ok = true;
        r.peakRssBytes = uint64_t(ru.ru_maxrss) * 1024;
    }
    r.seconds = since(t);
    return r;
}

// ---------------------------------------------------------------------------------------------
// Query points: hits of cosine gather rays from the primary hits of the scene's first camera,
// shuffled so consecutive queries are unrelated (the worst case for any cache).
struct QueryPoints {
    std::vector<openvdb::Vec3f> p, n;
};

QueryPoints gatherHitPoints(const EmbreeScene& rt, const PinholeCamera& cam, int size, int perHit) {
    QueryPoints q;
    Rng rng(5, 0);
    auto facing = [&](uint32_t tri, const glm::vec3& d) {
        const glm::vec3 n = rt.normal(tri);
        return glm::dot(n, d) < 0 ? n : -n;
    };
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const glm::vec3 d = cam.direction(x + 0.5f, y + 0.5f);
            const Hit h = rt.intersect(cam.eye(), d);
            if (!h.valid()) continue;
            const glm::vec3 n = facing(h.triangle, d);
            const glm::vec3 o = cam.eye() + h.t * d + rt.epsilon() * n;
            for (int g = 0; g < perHit; ++g) {
                const glm::vec3 gd = sampleCosineHemisphere(n, rng.uniform(), rng.uniform());
                const Hit gh = rt.intersect(o, gd);
                if (!gh.valid()) continue;
                const glm::vec3 gp = o + gh.t * gd, gn = facing(gh.triangle, gd);
                q.p.emplace_back(gp.x, gp.y, gp.z);
                q.n.emplace_back(gn.x, gn.y, gn.z);
            }
        }
    std::vector<size_t> order(q.p.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937(3));
    QueryPoints s;
    for (size_t i : order) s.p.push_back(q.p[i]), s.n.push_back(q.n[i]);
    return s;
}

// Single-thread ns per query over @p q (cycled; at least @p minSeconds and one pass).
// batch = 1: one lookup at a time; 64: lookupBatch of 64 consecutive points.
double nsPerQuery(const IrradianceSource& src, const QueryPoints& q, size_t batch, size_t limit,
                  double minSeconds) {
    auto lookup = src.makeLookup();
    const size_t n = std::min(q.p.size(), limit) / batch * batch;
    std::vector<openvdb::Vec3f> out(batch);
    double sum = 0.0;
    size_t done = 0;
    const auto t = Clock::now();
    double s = 0.0;
    do {
        for (size_t i = 0; i < n; i += batch) {
            lookup->lookupBatch(&q.p[i], &q.n[i], out.data(), batch);
            for (const auto& e : out) sum += e[0];
        }
        done += n;
        s = since(t);
    } while (s < minSeconds);
    if (sum == -1.0) log("impossible\n");  // keep the loop's results alive
    return 1e9 * s / double(done);
}

// Octree single lookups through CacheQuery::lookup itself (no virtual call per point).
double nsPerOctreeQuery(const OctreeCache& cache, const QueryPoints& q, double minSeconds) {
    CacheQuery query(cache);
    double sum = 0.0;
    size_t done = 0;
    const auto t = Clock::now();
    double s = 0.0;
    do {
        for (size_t i = 0; i < q.p.size(); ++i) sum += query.lookup(q.p[i], q.n[i])[0];
        done += q.p.size();
        s = since(t);
    } while (s < minSeconds);
    if (sum == -1.0) log("impossible\n");
    return 1e9 * s / double(done);
}

// Answers black without touching memory: a gather frame with it costs the rays alone.
struct NullSource : IrradianceSource {
    std::unique_ptr<IrradianceLookup> makeLookup() const override {
        struct L : IrradianceLookup {
            void lookupBatch(const openvdb::Vec3f*, const openvdb::Vec3f*, openvdb::Vec3f* out,
                             size_t count) override {
                for (size_t i = 0; i < count; ++i) out[i] = openvdb::Vec3f(0.f);
            }
        };
        return std::make_unique<L>();
    }
    const char* name() const override { return "none"; }
};

struct Frame {
    double seconds = 0;
    RenderStats stats;
    Image image;
};

Frame render(const EmbreeScene& rt, const LightSet& lights, const IrradianceSource* src,
             const PinholeCamera& cam, RenderOptions o) {
    Frame f;
    const auto t = Clock::now();
    f.image = renderImage(rt, lights, src, cam, o, &f.stats);
    f.seconds = since(t);
    return f;
}

// Raw rtcIntersect1 on recorded gather rays vs the same rays with the octree's batched lookups
// (what a final gather does per primary hit: prefetch at each hit, one batch per primary hit),
// single thread. Returns rays/s of both.
std::pair<double, double> rawVsGatherThroughput(const EmbreeScene& rt, const PinholeCamera& cam,
                                                const OctreeCache& cache, int size, int perHit) {
    std::vector<glm::vec3> org, dir;
    Rng rng(9, 0);
    for (int y = 0; y < size; ++y)
        for (int x = 0; x < size; ++x) {
            const glm::vec3 d = cam.direction(x + 0.5f, y + 0.5f);
            const Hit h = rt.intersect(cam.eye(), d);
            if (!h.valid()) continue;
            glm::vec3 n = rt.normal(h.triangle);
            if (glm::dot(n, d) > 0) n = -n;
            const glm::vec3 o = cam.eye() + h.t * d + rt.epsilon() * n;
            for (int g = 0; g < perHit; ++g) {
                org.push_back(o);
                dir.push_back(sampleCosineHemisphere(n, rng.uniform(), rng.uniform()));
            }
        }
    size_t hits = 0;
    const int reps = 3;
    double raw = 1e30, gather = 1e30;
    CacheQuery q(cache);
    const size_t batch = size_t(perHit);
    std::vector<openvdb::Vec3f> P(batch), N(batch), E(batch);
    double sum = 0;
    for (int r = 0; r < reps; ++r) {  // best of 3, interleaved, to damp the VM's drift
        raw = std::min(raw, timed([&] {
                           for (size_t i = 0; i < org.size(); ++i)
                               hits += rt.intersect(org[i], dir[i]).valid();
                       }));
        gather = std::min(gather, timed([&] {
                              for (size_t i = 0; i < org.size(); i += size_t(perHit)) {
                                  size_t n = 0;
                                  for (size_t g = i; g < i + size_t(perHit); ++g) {
                                      const Hit h = rt.intersect(org[g], dir[g]);
                                      if (!h.valid()) continue;
                                      const glm::vec3 x = org[g] + h.t * dir[g];
                                      glm::vec3 nn = rt.normal(h.triangle);
                                      if (glm::dot(nn, dir[g]) > 0) nn = -nn;
                                      P[n] = openvdb::Vec3f(x.x, x.y, x.z);
                                      N[n] = openvdb::Vec3f(nn.x, nn.y, nn.z);
                                      q.prefetch(P[n]);  // as the renderer does
                                      ++n;
                                  }
                                  q.lookupBatch(P.data(), N.data(), E.data(), n);
                                  for (size_t k = 0; k < n; ++k) sum += E[k][0];
                              }
                          }));
    }
    if (sum + double(hits) == -1.0) log("impossible\n");
    return {double(org.size()) / raw, double(org.size()) / gather};
}

std::string machine() {
    std::ifstream in("/proc/cpuinfo");
    std::string line, model = "unknown CPU";
    while (std::getline(in, line))
        if (line.rfind("model name", 0) == 0) {
            model = line.substr(line.find(':') + 2);
            break;
        }
    std::ifstream mem("/proc/meminfo");
    std::string key;
    uint64_t kb = 0;
    mem >> key >> kb;
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s, %u hardware threads, %.0f GiB RAM, GCC %s", model.c_str(),
                  std::thread::hardware_concurrency(), double(kb) / 1048576.0, __VERSION__);
    return buf;
}

struct Backend {
    std::string name;
    const IrradianceSource* source = nullptr;
    double store = 0, build = 0, precompute = 0, bake = 0;
    double direct = 0, gather = 0;
    double queryNs = 0, queryBatchNs = 0, queryNsBig = 0;
    RenderStats gatherStats;
};

}  // namespace

int main(int argc, char** argv) {
    Args a;
    CLI::App app{"vdb_bake_compare: octree texture vs kd-tree photon maps, side by side"};
    app.add_option("--scene", a.scene, "Scene (default: the bundled Cornell box)");
    app.add_option("--resolution", a.resolution, "Octree resolution (default 256)");
    app.add_option("--photons", a.photons, "Photons for every bake (default 1e6)");
    app.add_option("--width", a.width, "Frame width for visualization and gather (default 256)");
    app.add_option("--height", a.height, "Frame height (default 256)");
    app.add_option("--spp", a.spp, "Samples per pixel of those frames (default 2)");
    app.add_option("--gather-rays", a.gatherRays, "Gather rays per primary hit (default 64)");
    app.add_option("--knn", a.knn, "k of the k-NN estimates (default 50)");
    app.add_flag("!--no-big-scene", a.bigScene, "Skip the 200k-triangle query scene");
    app.add_option("--rss-photons", a.rssPhotons,
                   "Photon counts of the RSS sweep (default 1e6,1e7)")
        ->delimiter(',');
    app.add_option("--ref-size", a.refSize, "Quality test: image side (default 96)");
    app.add_option("--ref-spp", a.refSpp, "Quality test: path reference spp (default 2048)");
    app.add_option("--quality-spp", a.qualitySpp,
                   "Quality test: octree gather spp that sets the time budget (default 4)");
    app.add_option("--json", a.jsonPath, "Also write the figures as JSON to this file");
    app.add_option("--rss-backend", a.rssBackend, "RSS sweep: octree, kdtree-knn or both (default)")
        ->check(CLI::IsMember({"octree", "kdtree-knn", "both"}));
    app.add_flag("--rss-only", a.rssOnly,
                 "Only the peak-RSS sweep (e.g. with --rss-photons 1e6,1e8)");
    app.add_flag("--quick", a.quick, "Tiny sizes: checks that everything runs, measures nothing");
    CLI11_PARSE(app, argc, argv);
    try {
        if (!a.jsonPath.empty()) checkWritable(a.jsonPath);  // before minutes of work, not after
        for (double n : a.rssPhotons)
            if (!(n >= 1.0) || n != std::floor(n) || n > 1e10)
                throw UsageError("--rss-photons: photon counts must be whole numbers in [1, 1e10]");
        if (a.rssPhotons.size() < 2) throw UsageError("--rss-photons: give at least two counts");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_compare: error: %s\n", e.what());
        return 2;
    }
    if (a.quick) {
        a.resolution = 48;
        a.photons = 20000;
        a.width = a.height = 24;
        a.spp = 1;
        a.gatherRays = 8;
        a.knn = 20;
        a.bigScene = false;
        a.rssPhotons = {1e4, 2e4};
        a.refSize = 16;
        a.refSpp = 32;
        a.qualitySpp = 1;
    }
    const double minQuerySeconds = a.quick ? 0.01 : 0.5;
    json out;
    try {
        initOpenVdb();
        out["machine"] = machine();
        out["version"] = kVersion;
        out["scene"] = a.scene;
        out["settings"] = {{"resolution", a.resolution},
                           {"photons", a.photons},
                           {"width", a.width},
                           {"height", a.height},
                           {"spp", a.spp},
                           {"gather_rays", a.gatherRays},
                           {"knn", a.knn}};

        // 1. Peak RSS vs photon count, first: forking is only safe before TBB starts threads.
        json rss = json::array();
        for (const std::string b : {"octree", "kdtree-knn"})
            for (double n : a.rssPhotons) {
                if (a.rssBackend != "both" && a.rssBackend != b) continue;
                log("rss: %s bake of %.3g photons ...\n", b.c_str(), n);
                const RssResult r = rssOfBake(a, b, n);
                rss.push_back({{"backend", b},
                               {"photons", n},
                               {"ok", r.ok},
                               {"peak_rss_bytes", r.peakRssBytes},
                               {"seconds", r.seconds}});
            }
        out["rss"] = rss;
        if (a.rssOnly) {
            for (const auto& r : rss)
                std::printf("%-11s %10.3g photons  peak RSS %9.1f MiB  %7.1f s%s\n",
                            r["backend"].get<std::string>().c_str(), r["photons"].get<double>(),
                            double(r["peak_rss_bytes"].get<uint64_t>()) / 1048576.0,
                            r["seconds"].get<double>(), r["ok"].get<bool>() ? "" : "  (failed)");
            if (!a.jsonPath.empty()) writeFileAtomic(a.jsonPath, out.dump(2) + "\n");
            return 0;
        }

        Scene scene = loadScene(a.scene);
        EmbreeScene rt(scene);
        LightSet lights(scene);
        const Camera& cam0 = scene.cameras.empty() ? throw InputError(a.scene + ": no camera")
                                                   : scene.cameras.front();
        PinholeCamera cam(cam0, a.width, a.height);
        PhotonOptions po;
        po.photons = uint64_t(a.photons);

        // 2. Bakes. Pure photon tracing (no store, no splat) is common to both caches.
        log("bake: tracing only ...\n");
        std::atomic<uint64_t> sink{0};
        const double tTrace = timed([&] {
            forEachPhotonBatch(po, [&](size_t, uint64_t p0, uint64_t p1) {
                uint64_t local = 0;
                for (uint64_t p = p0; p < p1; ++p)
                    tracePhotonPath(rt, lights, po, p,
                                    [&](const glm::vec3&, const glm::vec3&, const glm::vec3&,
                                        const glm::vec3&) { ++local; });
                sink += local;
            });
        });
        log("bake: octree ...\n");
        VoxelizeOptions vo;
        vo.resolution = a.resolution;
        std::unique_ptr<OctreeCache> cache;
        const double tVox =
            timed([&] { cache = std::make_unique<OctreeCache>(voxelize(scene, vo)); });
        std::unique_ptr<PhotonAccumulator> acc;
        const double tSplat = timed([&] {
            acc = std::make_unique<PhotonAccumulator>(tracePhotons(rt, lights, *cache, po));
        });
        // Writing the sums into the clusters and building the query tables is part of making
        // the cache usable.
        const double tFinish = timed([&] {
            writeIrradiance(*acc, po.photons, *cache);
            cache->queryTable();
            acc.reset();
        });
        log("bake: kd-tree k-NN and precomputed 1-NN ...\n");
        PhotonMapBake knn = bakePhotonMap(rt, lights, po, CacheBackend::KdTreeKnn, a.knn);
        std::unique_ptr<PrecomputedIrradianceMap> nn;
        const double tPre =
            timed([&] { nn = std::make_unique<PrecomputedIrradianceMap>(*knn.knn); });
        OctreeSource octSrc(*cache);
        PhotonMapSource<KnnPhotonMap> knnSrc(*knn.knn, "kdtree-knn");
        PhotonMapSource<PrecomputedIrradianceMap> nnSrc(*nn, "kdtree-1nn");

        Backend oct, one, k;
        oct.name = "octree";
        oct.source = &octSrc;
        one.name = "kdtree-1nn";
        one.source = &nnSrc;
        k.name = "kdtree-knn";
        k.source = &knnSrc;
        oct.store = tSplat + tFinish - tTrace;
        oct.build = tVox;
        oct.bake = tVox + tSplat + tFinish;
        for (Backend* b : {&one, &k}) {
            b->store = knn.traceSeconds - tTrace;
            b->build = knn.buildSeconds;
        }
        one.precompute = tPre;
        one.bake = knn.traceSeconds + knn.buildSeconds + tPre;
        k.bake = knn.traceSeconds + knn.buildSeconds;

        // 3. Queries, single thread, shuffled gather hits.
        log("query: Cornell gather hits ...\n");
        {
            PinholeCamera qcam(cam0, 256, 256);
            const QueryPoints q = gatherHitPoints(rt, qcam, a.quick ? 16 : 256, 4);
            oct.queryNs = nsPerOctreeQuery(*cache, q, minQuerySeconds);
            oct.queryBatchNs = nsPerQuery(octSrc, q, 64, q.p.size(), minQuerySeconds);
            one.queryNs = nsPerQuery(nnSrc, q, 1, q.p.size(), minQuerySeconds);
            one.queryBatchNs = nsPerQuery(nnSrc, q, 64, q.p.size(), minQuerySeconds);
            k.queryNs = nsPerQuery(knnSrc, q, 1, 20000, minQuerySeconds);
            k.queryBatchNs = k.queryNs;  // the k-NN adapter has no batch path
            out["query_points"] = q.p.size();
        }
        if (a.bigScene) {
            log("query: 200k-triangle scene (bake + kd-trees) ...\n");
            Scene big = bench::displacedSpheres(200000);
            EmbreeScene brt(big);
            LightSet blights(big);
            VoxelizeOptions bvo;
            bvo.resolution = a.resolution;
            OctreeCache bcache = voxelize(big, bvo);
            writeIrradiance(tracePhotons(brt, blights, bcache, po), po.photons, bcache);
            PhotonMapBake bknn = bakePhotonMap(brt, blights, po, CacheBackend::KdTreeKnn, a.knn);
            PrecomputedIrradianceMap bnn(*bknn.knn);
            Camera bc;
            bc.eye = glm::vec3(5.f, 5.f, -9.f);
            bc.target = glm::vec3(5.f, 4.f, 5.f);
            bc.fovDegrees = 60.f;
            PinholeCamera bcam(bc, 256, 256);
            const QueryPoints q = gatherHitPoints(brt, bcam, 256, 4);
            OctreeSource bo(bcache);
            PhotonMapSource<PrecomputedIrradianceMap> b1(bnn, "kdtree-1nn");
            PhotonMapSource<KnnPhotonMap> bk(*bknn.knn, "kdtree-knn");
            oct.queryNsBig = nsPerOctreeQuery(bcache, q, minQuerySeconds);
            one.queryNsBig = nsPerQuery(b1, q, 1, q.p.size(), minQuerySeconds);
            k.queryNsBig = nsPerQuery(bk, q, 1, 20000, minQuerySeconds);
            out["big_scene"] = {
                {"triangles", big.triangleCount()},
                {"query_points", q.p.size()},
                {"octree_batch64_ns", nsPerQuery(bo, q, 64, q.p.size(), minQuerySeconds)}};
        }

        // 4. Frames: direct visualization and final gather, all threads, same rays per backend.
        RenderOptions ro;
        ro.width = a.width;
        ro.height = a.height;
        ro.spp = a.spp;
        ro.gatherRays = a.gatherRays;
        for (Backend* b : {&oct, &one, &k}) {
            log("frames: %s ...\n", b->name.c_str());
            ro.mode = RenderMode::Direct;
            b->direct = render(rt, lights, b->source, cam, ro).seconds;
            ro.mode = RenderMode::Gather;
            Frame f = render(rt, lights, b->source, cam, ro);
            b->gather = f.seconds;
            b->gatherStats = f.stats;
        }
        NullSource none;
        ro.mode = RenderMode::Gather;
        const double tGatherNoCache = render(rt, lights, &none, cam, ro).seconds;

        log("throughput: raw Embree vs gather with lookups ...\n");
        const auto [rawRays, gatherRays] = rawVsGatherThroughput(rt, PinholeCamera(cam0, 128, 128),
                                                                 *cache, a.quick ? 16 : 128, 64);

        // 5. Thread scaling 1 -> all: octree trace+splat, kd-tree bake, octree gather frame.
        log("threads: 1 thread ...\n");
        const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
        double oneSplat = 0, oneKd = 0, oneGather = 0;
        {
            tbb::global_control one1(tbb::global_control::max_allowed_parallelism, 1);
            oneSplat = timed([&] { tracePhotons(rt, lights, *cache, po); });
            oneKd = timed([&] {
                PhotonMapBake b = bakePhotonMap(rt, lights, po, CacheBackend::KdTree1nn, a.knn);
            });
            ro.mode = RenderMode::Gather;
            oneGather = render(rt, lights, &octSrc, cam, ro).seconds;
        }
        out["threads"] = {{"threads", hw},
                          {"octree_trace_splat_s", {{"1", oneSplat}, {"all", tSplat}}},
                          {"kdtree_1nn_bake_s", {{"1", oneKd}, {"all", one.bake}}},
                          {"octree_gather_s", {{"1", oneGather}, {"all", oct.gather}}}};

        // 6. Quality at equal time: relative RMSE against a long path-traced reference.
        log("quality: path reference %dx%d at %d spp ...\n", a.refSize, a.refSize, a.refSpp);
        json quality;
        {
            PinholeCamera qc(cam0, a.refSize, a.refSize);
            RenderOptions q;
            q.width = q.height = a.refSize;
            q.mode = RenderMode::Path;
            q.spp = a.refSpp;
            q.seed = 1000;  // independent of the compared renders
            const Frame ref = render(rt, lights, nullptr, qc, q);
            const std::vector<bool> mask = emitterPixels(rt, qc, a.refSize, a.refSize);
            q.seed = 1;
            q.mode = RenderMode::Gather;
            q.spp = a.qualitySpp;
            q.gatherRays = a.gatherRays;
            const Frame o = render(rt, lights, &octSrc, qc, q);
            const double budget = o.seconds;
            quality["reference"] = {
                {"spp", a.refSpp},
                {"seconds", ref.seconds},
                {"emitter_pixels_excluded", std::count(mask.begin(), mask.end(), true)}};
            quality["budget_seconds"] = budget;
            quality["octree"] = {{"spp", q.spp},
                                 {"gather_rays", q.gatherRaysOrDefault()},
                                 {"seconds", o.seconds},
                                 {"rel_rmse", relativeRmse(o.image, ref.image, mask)}};
            // Others: calibrate on a small run, then scale the sample count to the budget.
            auto equalTime = [&](const IrradianceSource* src, RenderMode mode, const char* key) {
                RenderOptions c = q;
                c.mode = mode;
                c.spp = mode == RenderMode::Path ? 16 : 1;
                const double t1 = render(rt, lights, src, qc, c).seconds;
                const double scale = budget / std::max(t1, 1e-6);
                if (mode == RenderMode::Path) {
                    c.spp = std::max(1, int(c.spp * scale));
                } else if (scale >= 1.0) {
                    c.spp = std::max(1, int(scale));
                } else {
                    c.gatherRays = std::max(1, int(c.gatherRaysOrDefault() * scale));
                }
                const Frame f = render(rt, lights, src, qc, c);
                quality[key] = {
                    {"spp", c.spp},
                    {"gather_rays", mode == RenderMode::Path ? 0 : c.gatherRaysOrDefault()},
                    {"seconds", f.seconds},
                    {"rel_rmse", relativeRmse(f.image, ref.image, mask)}};
            };
            equalTime(&nnSrc, RenderMode::Gather, "kdtree-1nn");
            equalTime(&knnSrc, RenderMode::Gather, "kdtree-knn");
            equalTime(nullptr, RenderMode::Path, "path");
        }
        out["quality"] = quality;

        // ---- Figures, table, targets --------------------------------------------------------
        auto fig = [&](const Backend& b) {
            return json{{"store_s", b.store},
                        {"build_s", b.build},
                        {"precompute_s", b.precompute},
                        {"bake_s", b.bake},
                        {"direct_s", b.direct},
                        {"gather_s", b.gather},
                        {"gather_query_s_summed", b.gatherStats.cacheQuerySeconds},
                        {"gather_rays_per_s", double(b.gatherStats.rays()) / b.gather},
                        {"query_ns", b.queryNs},
                        {"query_batch64_ns", b.queryBatchNs},
                        {"query_ns_200k", b.queryNsBig}};
        };
        out["trace_s"] = tTrace;
        out["octree"] = fig(oct);
        out["kdtree_1nn"] = fig(one);
        out["kdtree_knn"] = fig(k);
        out["octree"]["memory_bytes"] = cache->memoryBytes();
        out["kdtree_knn"]["memory_bytes"] = knn.knn->memoryBytes();
        out["kdtree_1nn"]["memory_bytes"] = knn.knn->memoryBytes() + nn->memoryBytes();
        out["kdtree"] = {{"stored_photons", knn.storedPhotons}, {"precomputed_points", nn->size()}};
        out["gather_no_cache_s"] = tGatherNoCache;
        out["raw_embree_rays_per_s"] = rawRays;
        out["gather_with_lookups_rays_per_s"] = gatherRays;

        std::printf("vdb_bake %s compare — %s\n", kVersion,
                    out["machine"].get<std::string>().c_str());
        std::printf(
            "scene %s, octree resolution %d, %.3g photons (%zu hits stored by the kd-trees), "
            "frames %dx%d x %d spp, %d gather rays\n\n",
            a.scene.c_str(), a.resolution, a.photons, knn.storedPhotons, a.width, a.height, a.spp,
            a.gatherRays);
        std::printf("%-34s %12s %12s %12s %11s\n", "stage (seconds unless noted)", "octree",
                    "kdtree-1nn", "kdtree-knn", "1nn/octree");
        auto row = [](const char* name, double o, double n1, double kn, bool ratio = true) {
            std::printf("%-34s %12.4g %12.4g %12.4g", name, o, n1, kn);
            if (ratio && o > 0) std::printf(" %10.2fx", n1 / o);
            std::printf("\n");
        };
        row("photon tracing (shared)", tTrace, tTrace, tTrace, false);
        row("store: splat / append", oct.store, one.store, k.store);
        row("build: voxelize / kd-tree", oct.build, one.build, k.build);
        row("precompute irradiance", 0, one.precompute, 0, false);
        row("bake total", oct.bake, one.bake, k.bake);
        row("direct visualization", oct.direct, one.direct, k.direct);
        row("final gather", oct.gather, one.gather, k.gather);
        row("query ns, Cornell, single", oct.queryNs, one.queryNs, k.queryNs);
        row("query ns, Cornell, batch of 64", oct.queryBatchNs, one.queryBatchNs, k.queryBatchNs);
        if (a.bigScene)
            row("query ns, 200k tris, single", oct.queryNsBig, one.queryNsBig, k.queryNsBig);
        std::printf("\ngather frame without cache lookups (rays only): %.4g s\n", tGatherNoCache);
        std::printf(
            "raw Embree on gather rays %.3g rays/s; with octree lookups %.3g rays/s (1 thread)\n",
            rawRays, gatherRays);

        std::printf("\npeak RSS of a bake (forked child, cache in memory, no file written):\n");
        for (const auto& r : rss)
            std::printf("  %-11s %10.3g photons  %9.1f MiB%s\n",
                        r["backend"].get<std::string>().c_str(), r["photons"].get<double>(),
                        double(r["peak_rss_bytes"].get<uint64_t>()) / 1048576.0,
                        r["ok"].get<bool>() ? "" : "  (failed)");
        std::printf(
            "\nthread scaling 1 -> %u: octree trace+splat %.2fx, kdtree-1nn bake %.2fx, "
            "octree gather %.2fx\n",
            hw, oneSplat / tSplat, oneKd / one.bake, oneGather / oct.gather);
        std::printf(
            "\nquality at equal time (%dx%d, budget %.3g s = octree gather at %d spp), "
            "relative RMSE vs path at %d spp\n(pixels showing the light, and their neighbours, "
            "excluded):\n",
            a.refSize, a.refSize, quality["budget_seconds"].get<double>(), a.qualitySpp, a.refSpp);
        for (const char* key : {"octree", "kdtree-1nn", "kdtree-knn", "path"}) {
            const json& qk = quality[key];
            std::printf("  %-11s spp %5d  gather rays %3d  %7.3g s  rel. RMSE %.4f\n", key,
                        qk["spp"].get<int>(), qk["gather_rays"].get<int>(),
                        qk["seconds"].get<double>(), qk["rel_rmse"].get<double>());
        }

        // Targets of issue #5.
        const bool octreeSwept = a.rssBackend != "kdtree-knn";
        const double rssLow = octreeSwept ? double(rss[0]["peak_rss_bytes"].get<uint64_t>()) : 0;
        const double rssHigh =
            octreeSwept ? double(rss[a.rssPhotons.size() - 1]["peak_rss_bytes"].get<uint64_t>())
                        : 0;
        json targets = json::array();
        auto target = [&](const char* name, double value, const char* op, double goal) {
            const bool met = std::string(op) == ">=" ? value >= goal : value <= goal;
            targets.push_back({{"name", name},
                               {"value", value},
                               {"goal", std::string(op) + " " + std::to_string(goal)},
                               {"met", met}});
        };
        target("query speedup vs kdtree-1nn, batched", one.queryNs / oct.queryBatchNs, ">=", 20);
        target("query speedup vs kdtree-1nn, single", one.queryNs / oct.queryNs, ">=", 20);
        target("octree query ns, batched", oct.queryBatchNs, "<=", 20);
        target("octree query ns, single", oct.queryNs, "<=", 20);
        target("gather frame speedup vs kdtree-1nn", one.gather / oct.gather, ">=", 4);
        target("cache query share of gather time", (oct.gather - tGatherNoCache) / oct.gather,
               "<=", 0.10);
        target("gather rays / raw Embree rays", gatherRays / rawRays, ">=", 0.80);
        target("bake speedup vs kdtree-1nn (trace+build+precompute)", one.bake / oct.bake, ">=", 3);
        target("octree RSS at max / min photons of the sweep", rssLow > 0 ? rssHigh / rssLow : 0,
               "<=", 1.1);
        out["targets"] = targets;
        std::printf("\ntargets (issue #5):\n");
        for (const auto& t : targets)
            std::printf("  %-52s %9.3f  goal %-12s %s\n", t["name"].get<std::string>().c_str(),
                        t["value"].get<double>(), t["goal"].get<std::string>().c_str(),
                        t["met"].get<bool>() ? "met" : "MISSED");
        // The two goals of issue #21, measured above: trace + splat at 1 thread over all threads
        // (section 5 against section 2), and the bake against the kd-tree 1-NN's.
        json goals = json::array();
        auto goal = [&](const char* name, double value, double atLeast) {
            char g[32];
            std::snprintf(g, sizeof g, ">= %g", atLeast);
            goals.push_back(
                {{"name", name}, {"value", value}, {"goal", g}, {"met", value >= atLeast}});
        };
        char scalingName[96];
        std::snprintf(scalingName, sizeof scalingName,
                      "octree trace+splat speedup, 1 -> %u threads", hw);
        goal(scalingName, oneSplat / tSplat, 1.8);
        goal("bake speedup vs kdtree-1nn (trace+build+precompute)", one.bake / oct.bake, 3.0);
        out["goals_issue21"] = goals;
        std::printf("\ngoals (issue #21):\n");
        for (const auto& g : goals)
            std::printf("  %-52s %9.3f  goal %-12s %s\n", g["name"].get<std::string>().c_str(),
                        g["value"].get<double>(), g["goal"].get<std::string>().c_str(),
                        g["met"].get<bool>() ? "met" : "MISSED");
        std::printf(
            "  (trace+splat %.4g s at 1 thread, %.4g s at %u; bake %.4g s octree, %.4g s "
            "kdtree-1nn)\n",
            oneSplat, tSplat, hw, oct.bake, one.bake);
        if (a.quick) std::printf("\n(--quick: tiny sizes; these figures measure nothing)\n");
        if (!a.jsonPath.empty()) writeFileAtomic(a.jsonPath, out.dump(2) + "\n");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_compare: error: %s\n", e.what());
        return 1;
    }
    return 0;
}
