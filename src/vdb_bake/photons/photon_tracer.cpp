#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/util/constants.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <glm/geometric.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "vdb_bake/photons/photon_dump.h"
#include "vdb_bake/photons/splat_visibility.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/morton.h"
#include "vdb_bake/util/random.h"

namespace vdb_bake {

double automaticRadius(const OctreeCache& cache, uint64_t photons) {
    double area = 0.0;
    for (const auto& c : cache.clusters()) area += c.area;
    const double s = cache.voxelSize();
    const double h =
        std::sqrt(kPhotonsPerKernel * area / (kPi * double(std::max<uint64_t>(photons, 1))));
    return std::min(std::max(h - 0.5 * s, 0.5 * s), maxRadius(s * cache.info.resolution));
}

void checkRadius(double radius, double gridSide, double voxelSize) {
    if (radius > maxRadius(gridSide)) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      VDB_OPT("radius") " %.6g: wider than the grid (%.6g world units along its "
                      "longest axis); a kernel that wide blurs all lighting into one value",
                      radius, gridSide);
        throw UsageError(buf);
    }
    const double least = 0.5 * voxelSize;
    if (radius > 0.0 && radius < least) {
        // The least radius rounded up at 6 digits (%.6g may round it down to a refused value).
        const double scale = std::pow(10.0, 5.0 - std::floor(std::log10(least)));
        char min[32];
        std::snprintf(min, sizeof min, "%.6g", std::ceil(least * scale) / scale);
        if (!(std::strtod(min, nullptr) >= least)) std::snprintf(min, sizeof min, "%.17g", least);
        char buf[224];
        std::snprintf(buf, sizeof buf,
                      VDB_OPT("radius") " %.6g: narrower than half a voxel (voxel %.6g world "
                      "units), so a photon hit can miss every voxel around it; give at least %s, "
                      "or no radius (automatic)",
                      radius, voxelSize, min);
        throw UsageError(buf);
    }
}

void validate(const PhotonOptions& o) {
    if (o.photons < 1) throw UsageError(VDB_OPT("photons") ": must be >= 1");
    if (o.photons > kMaxPhotons)
        throw UsageError(VDB_OPT("photons") ": at most 2^40 photons per bake");
    if (!std::isfinite(o.radius) || o.radius < 0.0)
        throw UsageError(
            VDB_OPT("radius") ": must be a positive number of world units (0 = automatic)");
    if (o.maxDepth < 1) throw UsageError(VDB_OPT("max_depth") ": must be >= 1");
    if (!(o.targetError >= 0.0 && o.targetError <= 1.0)) throw UsageError(kTargetErrorRange);
    const uint64_t last = o.last ? o.last : o.photons;
    if (o.first >= last || last > o.photons)
        throw UsageError("photon range [" + std::to_string(o.first) + ", " + std::to_string(last) +
                         ") is empty or beyond " VDB_OPT("photons") " " +
                         std::to_string(o.photons));
}

const char* accumulatorModeName(AccumulatorMode mode) {
    return enumName(kAccumulatorModeNames, mode);
}

AccumulatorMode parseAccumulatorMode(const std::string& name) {
    return parseEnum(kAccumulatorModeNames, name, "accumulator", "mode");
}

bool useSharedAccumulator(AccumulatorMode mode, uint64_t clusters, int threads) {
    if (mode != AccumulatorMode::Auto) return mode == AccumulatorMode::Shared;
    const double copies =
        double(threads) * double(clusters) * double(PhotonAccumulator::kBytesPerCluster);
    return threads > 1 && copies > 0.25 * double(physicalMemoryBytes());
}

PhotonAccumulator tracePhotons(const EmbreeScene& rt, const LightSet& lights,
                               const OctreeCache& cache, const PhotonOptions& options,
                               PhotonStats* stats, const ProgressFn& progress, PhotonDump* dump,
                               const Interrupter* interrupter) {
    validate(options);
    const auto t0 = std::chrono::steady_clock::now();
    checkRadius(options.radius, cache.voxelSize() * cache.info.resolution, cache.voxelSize());
    const double radius =
        options.radius > 0.0 ? options.radius : automaticRadius(cache, options.photons);
    const double h = radius + 0.5 * cache.voxelSize();
    const glm::dvec3 total = lights.totalPower();
    const double totalWatts = total.x + total.y + total.z;
    const std::vector<SplatRecord> table = makeSplatTable(cache);
    // The splat's visibility tests (cache/splat.h), answered by the ray tracer.
    const SceneSplatVisibility visibility(rt, cache, h);

    const uint64_t first = options.first, last = options.last ? options.last : options.photons;
    // One shared accumulator, or one per thread (AccumulatorMode); the same sums either way.
    const bool shared = useSharedAccumulator(options.accumulator, cache.clusterCount(),
                                             tbb::this_task_arena::max_concurrency());
    PhotonAccumulator sharedAcc = PhotonAccumulator::forCache(cache, totalWatts, shared);
    sharedAcc.setShared(shared);
    // Per thread: a splatter, an accumulator (unless shared; see splat.h on why not shared) and a
    // buffer of pending hits (PendingHit, photon_tracer.h). Hits land all over the scene, so
    // splatting them as they come touches cold cache lines for every receiver; a buffer sorted
    // along a Morton curve before it is splatted makes consecutive kernels overlap and reuse
    // those lines. The buffer has a fixed size (kPendingHits), so memory stays independent of
    // the photon count, and the integer sums make the order irrelevant to the result.
    struct Worker {
        Splatter splatter;
        PhotonAccumulator acc;
        std::vector<PendingHit> pending;
        uint64_t hits = 0, lost = 0, receivers = 0;
        uint64_t photonsPending = 0;  // traced photons whose hits wait in `pending` (progress)
    };
    const openvdb::Vec3d origin = cache.transform().indexToWorld(openvdb::Vec3d(0.0));
    const double invS = 1.0 / cache.voxelSize();
    // Morton key of the hit's voxel pair (2x2x2 voxels share a key), 21 bits per axis.
    // Bit b of axis a goes to bit 3b + a (util/morton.h; the key the bit-by-bit loop gave).
    auto mortonKey = [&](const glm::vec3& x) {
        uint64_t key = 0;
        for (int a = 0; a < 3; ++a) {
            const double v = (double(x[a]) - origin[a]) * invS * 0.5 + double(1 << 20);
            const uint64_t c = uint64_t(std::clamp(v, 0.0, double((1 << 21) - 1)));
            key |= spreadBits3(c) << a;
        }
        return key;
    };
    // Progress counts a photon as done once its hits are splatted: splatting the buffers takes
    // most of the pass (~80% on the Cornell box), and a bar counting traced photons sat at 100%
    // while the last buffers were splatted. Tracing a photon counts kTraceShare of it, its
    // splat the rest, in 1/1024 photon units, advanced after each chunk of a flush.
    constexpr double kTraceShare = 0.2;
    const uint64_t totalPhotons = last - first;
    std::atomic<uint64_t> traced{0}, splattedFx{0};
    auto report = [&] {
        if (!progress) return;
        const double done = kTraceShare * double(traced.load()) +
                            (1.0 - kTraceShare) * double(splattedFx.load()) / 1024.0;
        progress(std::min(uint64_t(done), totalPhotons), totalPhotons);
    };
    // A full buffer is sorted by its thread, then splatted in chunks of kSplatChunk hits that
    // any thread may take (each into its own accumulator and counters: integer sums, so who
    // splats which hit does not change a bit). With each thread splatting its own buffer, the
    // pass ended waiting on the thread with the longer last buffer (up to kPendingHits hits,
    // ~0.1 s on the Cornell box); now the last buffers are shared out chunk by chunk.
    // The thread that sorted a buffer waits in an isolated region, so it takes only chunks of
    // that buffer and never traces photons into the buffer being read.
    constexpr size_t kSplatChunk = 4096;
    tbb::enumerable_thread_specific<Worker> workers([&] {
        Worker w{Splatter(cache, table.data(), h, rt.scene().metersPerUnit, &visibility),
                 PhotonAccumulator::forCache(cache, totalWatts, !shared),
                 {}};
        w.pending.reserve(kPendingHits);
        return w;
    });
    auto sortPending = [](Worker& w) {
        std::sort(w.pending.begin(), w.pending.end(),
                  [](const PendingHit& a, const PendingHit& b) { return a.key < b.key; });
    };
    // Splats hits [i0, i1) of a buffer of @p n hits holding @p photonsFx photons' hits (progress).
    auto splatChunk = [&](const std::vector<PendingHit>& hits, size_t i0, size_t i1,
                          uint64_t photonsFx) {
        Worker& w = workers.local();
        PhotonAccumulator& into = shared ? sharedAcc : w.acc;
        for (size_t i = i0; i < i1; ++i) {
            const PendingHit& ph = hits[i];
            const int r = w.splatter.splat(ph.x, ph.ng, ph.dir, ph.power, into);
            ++w.hits;
            w.receivers += uint64_t(r);
            if (r == 0) ++w.lost;
        }
        if (progress) {
            const uint64_t n = hits.size();
            splattedFx += photonsFx * i1 / n - photonsFx * i0 / n;
            report();
        }
    };
    // Splats every hit of the (sorted) buffers @p bufs, sharing the chunks among the threads.
    auto splatBuffers = [&](const std::vector<Worker*>& bufs) {
        std::vector<std::pair<Worker*, size_t>> chunks;  // buffer, first hit
        for (Worker* w : bufs)
            for (size_t i = 0; i < w->pending.size(); i += kSplatChunk) chunks.push_back({w, i});
        tbb::this_task_arena::isolate([&] {
            tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks.size(), 1),
                              [&](const tbb::blocked_range<size_t>& r) {
                                  for (size_t c = r.begin(); c != r.end(); ++c) {
                                      const Worker& w = *chunks[c].first;
                                      const size_t i0 = chunks[c].second;
                                      splatChunk(w.pending, i0,
                                                 std::min(i0 + kSplatChunk, w.pending.size()),
                                                 w.photonsPending * 1024);
                                  }
                              });
        });
        for (Worker* w : bufs) {
            if (progress && w->pending.empty()) splattedFx += w->photonsPending * 1024;
            w->photonsPending = 0;
            w->pending.clear();
        }
        report();
    };
    auto flush = [&](Worker& w) {
        sortPending(w);
        splatBuffers({&w});
    };
    forEachPhotonBatch(
        options,
        [&](size_t, uint64_t p0, uint64_t p1) {
            Worker& worker = workers.local();
            std::vector<DumpedHit> dumped;  // this batch's hits for the dump
            uint64_t batchHits = 0;
            for (uint64_t p = p0; p < p1; ++p) {
                tracePhotonPath(
                    rt, lights, options, p,
                    [&](const glm::vec3& x, const glm::vec3& ng, const glm::vec3& dir,
                        const glm::vec3& power) {
                        // Flush when full, even mid-batch, so the buffer never grows.
                        if (worker.pending.size() == kPendingHits) flush(worker);
                        worker.pending.push_back({mortonKey(x), x, ng, dir, power});
                        ++batchHits;
                    },
                    float(kSplatPowerScale));
                // The dump records power as 1/photons of the light's: its sampled photons are
                // traced again with that scale (the same random stream, so the same path).
                if (dump && dump->wants(p)) {
                    int32_t bounce = 0;
                    tracePhotonPath(
                        rt, lights, options, p,
                        [&](const glm::vec3& x, const glm::vec3& ng, const glm::vec3& dir,
                            const glm::vec3& power) {
                            const glm::vec3 side = glm::dot(ng, dir) < 0.f ? ng : -ng;
                            dumped.push_back({p, bounce++, openvdb::Vec3f(x.x, x.y, x.z),
                                              openvdb::Vec3f(side.x, side.y, side.z),
                                              openvdb::Vec3f(power.x, power.y, power.z)});
                        });
                }
            }
            if (dump) {
                dump->countHits(batchHits);
                dump->add(dumped);
            }
            worker.photonsPending += p1 - p0;
            traced += p1 - p0;
            report();
        },
        interrupter);
    // The last buffers: sorted each by a thread, then splatted together, chunk by chunk.
    std::vector<Worker*> all;
    for (Worker& w : workers) all.push_back(&w);
    tbb::parallel_for(size_t(0), all.size(), [&](size_t i) { sortPending(*all[i]); });
    splatBuffers(all);
    all.clear();
    for (Worker& w : workers) all.push_back(&w);  // splatBuffers may have added workers
    uint64_t hits = 0, lost = 0, receivers = 0, tests = 0, occluded = 0;
    for (Worker& w : workers) {
        hits += w.hits;
        lost += w.lost;
        receivers += w.receivers;
        tests += w.splatter.visibilityTests();
        occluded += w.splatter.occludedReceivers();
    }

    // Integer sums: the merge order does not change a bit.
    // The first thread's sums take the others' (merge() is parallel); no zeroed copy.
    VDB_BAKE_CHECK(shared || !all.empty(), "photon pass without a worker");
    PhotonAccumulator acc = shared ? std::move(sharedAcc) : std::move(all.front()->acc);
    acc.setShared(false);
    if (!shared)
        for (size_t i = 1; i < all.size(); ++i) acc.merge(all[i]->acc);

    if (stats) {
        stats->emitted = last - first;
        stats->hits = hits;
        stats->lostHits = lost;
        stats->receivers = receivers;
        stats->visibilityTests = tests;
        stats->occludedReceivers = occluded;
        stats->radius = radius;
        stats->kernelRadius = h;
        stats->splatThreads = all.size();
        stats->sharedAccumulator = shared;
        stats->seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return acc;
}

void writeIrradiance(const PhotonAccumulator& acc, uint64_t photons, OctreeCache& cache) {
    acc.writeTo(cache, 1.0 / (kSplatPowerScale * double(std::max<uint64_t>(photons, 1))));
}

void bakePhotons(const EmbreeScene& rt, const LightSet& lights, OctreeCache& cache,
                 const PhotonOptions& options, PhotonStats* stats, const ProgressFn& progress,
                 PhotonDump* dump, const Interrupter* interrupter) {
    PhotonStats local;
    PhotonAccumulator acc =
        tracePhotons(rt, lights, cache, options, &local, progress, dump, interrupter);
    writeIrradiance(acc, options.photons, cache);
    cache.info.photons = options.photons;
    cache.info.radius = local.radius;
    cache.info.seed = options.seed;
    cache.info.maxDepth = options.maxDepth;
    if (stats) *stats = local;
}

void bakePhotons(const Scene& scene, OctreeCache& cache, const PhotonOptions& options,
                 PhotonStats* stats, const ProgressFn& progress) {
    validate(options);
    LightSet lights(scene);
    EmbreeScene rt(scene);
    bakePhotons(rt, lights, cache, options, stats, progress);
}

}  // namespace vdb_bake
