#include "vdb_bake/photons/photon_tracer.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <glm/geometric.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

double automaticRadius(const OctreeCache& cache, uint64_t photons) {
    double area = 0.0;
    for (const auto& c : cache.clusters()) area += c.area;
    const double s = cache.voxelSize();
    const double h = std::sqrt(kPhotonsPerKernel * area / (kPi * double(std::max<uint64_t>(photons, 1))));
    return std::max(h - 0.5 * s, 0.5 * s);
}

void validate(const PhotonOptions& o) {
    if (o.photons < 1) throw UsageError("--photons: must be >= 1");
    if (o.photons > kMaxPhotons) throw UsageError("--photons: at most 2^40 photons per bake");
    if (!std::isfinite(o.radius) || o.radius < 0.0)
        throw UsageError("--radius: must be a positive number of world units (0 = automatic)");
    if (o.maxDepth < 1) throw UsageError("--max-depth: must be >= 1");
    const uint64_t last = o.last ? o.last : o.photons;
    if (o.first >= last || last > o.photons)
        throw UsageError("photon range [" + std::to_string(o.first) + ", " + std::to_string(last) +
                         ") is empty or beyond --photons " + std::to_string(o.photons));
}

PhotonAccumulator tracePhotons(const EmbreeScene& rt, const LightSet& lights,
                               const OctreeCache& cache, const PhotonOptions& options,
                               PhotonStats* stats, const ProgressFn& progress) {
    validate(options);
    const auto t0 = std::chrono::steady_clock::now();
    const double radius = options.radius > 0.0 ? options.radius : automaticRadius(cache, options.photons);
    const double h = radius + 0.5 * cache.voxelSize();
    const glm::dvec3 total = lights.totalPower();
    const double totalWatts = total.x + total.y + total.z;
    const std::vector<SplatRecord> table = makeSplatTable(cache);

    const uint64_t first = options.first, last = options.last ? options.last : options.photons;
    // Per thread: a splatter and an accumulator (see splat.h on why not shared atomics).
    struct Worker {
        Splatter splatter;
        PhotonAccumulator acc;
    };
    tbb::enumerable_thread_specific<Worker> workers([&] {
        return Worker{Splatter(cache, table.data(), h, rt.scene().metersPerUnit),
                      PhotonAccumulator::forCache(cache, totalWatts)};
    });
    std::atomic<uint64_t> hits{0}, lost{0}, receivers{0}, done{0};

    forEachPhotonBatch(options, [&](size_t, uint64_t p0, uint64_t p1) {
        Worker& worker = workers.local();
        Splatter& splatter = worker.splatter;
        PhotonAccumulator& acc = worker.acc;
        uint64_t bHits = 0, bLost = 0, bRecv = 0;
        for (uint64_t p = p0; p < p1; ++p)
            tracePhotonPath(rt, lights, options, p,
                            [&](const glm::vec3& x, const glm::vec3& ng, const glm::vec3& dir,
                                const glm::vec3& power) {
                                const int r = splatter.splat(x, ng, dir, power, acc);
                                ++bHits;
                                bRecv += uint64_t(r);
                                if (r == 0) ++bLost;
                            });
        hits += bHits;
        lost += bLost;
        receivers += bRecv;
        const uint64_t d = done += (p1 - p0);
        if (progress) progress(d, last - first);
    });

    // Integer sums: the merge order does not change a bit.
    PhotonAccumulator acc = PhotonAccumulator::forCache(cache, totalWatts);
    for (const Worker& w : workers) acc.merge(w.acc);

    if (stats) {
        stats->emitted = last - first;
        stats->hits = hits;
        stats->lostHits = lost;
        stats->receivers = receivers;
        stats->radius = radius;
        stats->kernelRadius = h;
        stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return acc;
}

void bakePhotons(const Scene& scene, OctreeCache& cache, const PhotonOptions& options,
                 PhotonStats* stats, const ProgressFn& progress) {
    validate(options);
    LightSet lights(scene);
    EmbreeScene rt(scene);
    PhotonStats local;
    PhotonAccumulator acc = tracePhotons(rt, lights, cache, options, &local, progress);
    acc.writeTo(cache);
    cache.info.photons = options.photons;
    cache.info.radius = local.radius;
    cache.info.seed = options.seed;
    cache.info.maxDepth = options.maxDepth;
    if (stats) *stats = local;
}

}  // namespace vdb_bake
