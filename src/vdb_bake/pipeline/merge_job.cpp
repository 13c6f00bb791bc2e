#include "vdb_bake/pipeline/merge_job.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cinttypes>
#include <cstdlib>
#include <cstdio>
#include <filesystem>

#include "vdb_bake/cache/mip.h"
#include "vdb_bake/pipeline/bake_internal.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/version.h"

namespace vdb_bake {

namespace {

// A whole number of at most 20 digits that fits 64 bits, else false.
bool parseCount(const std::string& s, uint64_t& out) {
    if (s.empty() || s.size() > 20 || s.find_first_not_of("0123456789") != std::string::npos)
        return false;
    errno = 0;
    const unsigned long long v = std::strtoull(s.c_str(), nullptr, 10);
    if (errno == ERANGE) return false;
    out = v;
    return true;
}

// floor(a b / c) without overflow for a, b <= c <= 2^40 photons (and K <= N).
__extension__ typedef unsigned __int128 Uint128;
uint64_t mulDiv(uint64_t a, uint64_t b, uint64_t c) {
    return uint64_t(Uint128(a) * b / c);
}

std::string hex64(uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
    return buf;
}

// Sorted, adjacent ranges joined.
std::vector<PhotonRange> joinRanges(std::vector<PhotonRange> r) {
    std::sort(r.begin(), r.end(),
              [](const PhotonRange& a, const PhotonRange& b) { return a.first < b.first; });
    std::vector<PhotonRange> out;
    for (const PhotonRange& x : r) {
        if (!out.empty() && out.back().last == x.first)
            out.back().last = x.last;
        else
            out.push_back(x);
    }
    return out;
}

std::string rangeList(const std::vector<PhotonRange>& ranges) {
    std::string s;
    for (const PhotonRange& r : ranges) s += (s.empty() ? "" : " ") + formatRange(r);
    return s;
}

struct Input {
    std::string path;
    ShardHeader header;
    uint64_t bytes = 0;
};

// Reads every header and refuses what cannot be merged. Returns the inputs sorted by first photon.
std::vector<Input> checkInputs(const MergeJobOptions& o) {
    std::vector<Input> in;
    for (const std::string& path : o.shards) {
        ShardReader r(path);
        in.push_back({path, r.header(), r.fileBytes()});
    }
    const Input& ref = in.front();
    for (const Input& x : in) {
        const std::string d = headerDifference(x.header, ref.header);
        if (!d.empty())
            throw InputError(x.path + ": not a shard of the same bake as " + ref.path + ": " + d);
    }
    // Overlaps: every range of every shard against the others, in photon order.
    struct Piece {
        PhotonRange r;
        const Input* from;
    };
    std::vector<Piece> pieces;
    for (const Input& x : in)
        for (const PhotonRange& r : x.header.ranges) pieces.push_back({r, &x});
    std::sort(pieces.begin(), pieces.end(), [](const Piece& a, const Piece& b) {
        return a.r.first != b.r.first ? a.r.first < b.r.first : a.r.last < b.r.last;
    });
    for (size_t i = 1; i < pieces.size(); ++i) {
        const Piece& a = pieces[i - 1];
        const Piece& b = pieces[i];
        if (b.r.first < a.r.last)
            throw InputError(a.from->path + " and " + b.from->path + ": both hold photons " +
                             formatRange({b.r.first, std::min(a.r.last, b.r.last)}) +
                             " (overlapping shards would count them twice)");
    }
    if (!o.partial) {
        const uint64_t n = ref.header.photons;
        std::vector<PhotonRange> missing;
        uint64_t at = 0, missingPhotons = 0;
        for (const Piece& p : pieces) {
            if (p.r.first > at) missing.push_back({at, p.r.first});
            at = p.r.last;
        }
        if (at < n) missing.push_back({at, n});
        for (const PhotonRange& r : missing) missingPhotons += r.count();
        if (!missing.empty()) {
            std::string more;
            if (missing.size() > 1)
                more = " and " + std::to_string(missing.size() - 1) + " more range" +
                       (missing.size() > 2 ? "s" : "") + ", " + std::to_string(missingPhotons) +
                       " of " + std::to_string(n) + " photons in all";
            throw InputError(
                "merge: photons " + formatRange(missing.front()) + " are missing" + more +
                ": no shard given holds them (bake them with " VDB_OPT("photon_range") " " +
                std::to_string(missing.front().first) + ":" +
                std::to_string(missing.front().count()) + ", or merge " VDB_OPT("partial") ")");
        }
    }
    std::sort(in.begin(), in.end(), [](const Input& a, const Input& b) {
        return a.header.ranges.front().first < b.header.ranges.front().first;
    });
    return in;
}

// Adds every input's sums into one accumulator, one shard and one chunk at a time.
PhotonAccumulator sumInputs(const std::vector<Input>& in, const Interrupter* interrupter) {
    const ShardHeader& h = in.front().header;
    PhotonAccumulator acc(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    for (const Input& x : in) {
        ShardReader r(x.path);
        // The file must still be the one checked (a task requeued meanwhile rewrites it whole).
        if (!headerDifference(r.header(), h).empty() || !(r.header().ranges == x.header.ranges))
            throw InputError(x.path + ": changed while merging");
        r.addTo(acc, interrupter);
    }
    return acc;
}

std::string shardList(const std::vector<Input>& in) {
    std::string s;
    for (const Input& x : in)
        s += (s.empty() ? "" : "; ") + x.path + " " + rangeList(x.header.ranges);
    return s;
}

}  // namespace

PhotonRange shardIndexRange(uint64_t index, uint64_t count, uint64_t photons) {
    return {mulDiv(index, photons, count), mulDiv(index + 1, photons, count)};
}

PhotonRange resolveShardRange(const std::string& shardIndex, const std::string& photonRange,
                              const std::string& shardPath, uint64_t photons) {
    if (!shardIndex.empty() && !photonRange.empty())
        throw UsageError(
            VDB_OPT("shard_index") ": not with " VDB_OPT("photon_range") " (give one of them)");
    if (!shardIndex.empty() && shardPath.empty())
        throw UsageError(VDB_OPT("shard_index") ": needs " VDB_OPT("shard") " OUT.vdbshard");
    if (!photonRange.empty() && shardPath.empty())
        throw UsageError(VDB_OPT("photon_range") ": needs " VDB_OPT("shard") " OUT.vdbshard");
    if (shardIndex.empty() && photonRange.empty()) {
        if (!shardPath.empty())
            throw UsageError(VDB_OPT("shard") ": needs " VDB_OPT("shard_index") " I/K or " VDB_OPT(
                "photon_range") " START:COUNT");
        return {0, photons};
    }
    if (!shardIndex.empty()) {
        const std::string flag = VDB_OPT("shard_index") " " + shardIndex + ": ";
        const size_t slash = shardIndex.find('/');
        uint64_t i = 0, k = 0;
        if (slash == std::string::npos || !parseCount(shardIndex.substr(0, slash), i) ||
            !parseCount(shardIndex.substr(slash + 1), k))
            throw UsageError(flag + "expected I/K with whole numbers 0 <= I < K, e.g. 0/4");
        if (k < 1) throw UsageError(flag + "K must be >= 1");
        if (i >= k) throw UsageError(flag + "I must be in [0, K), shards are numbered from 0");
        if (k > photons)
            throw UsageError(flag + "K must be <= " VDB_OPT("photons") " (" +
                             std::to_string(photons) + "), else a shard would be empty");
        return shardIndexRange(i, k, photons);
    }
    const std::string flag = VDB_OPT("photon_range") " " + photonRange + ": ";
    const size_t colon = photonRange.find(':');
    uint64_t start = 0, count = 0;
    if (colon == std::string::npos || !parseCount(photonRange.substr(0, colon), start) ||
        !parseCount(photonRange.substr(colon + 1), count))
        throw UsageError(flag + "expected START:COUNT with whole numbers, e.g. 0:250000");
    if (count < 1) throw UsageError(flag + "COUNT must be >= 1");
    if (start >= photons || count > photons - start)
        throw UsageError(flag + "START+COUNT must be <= " VDB_OPT("photons") " (" +
                         std::to_string(photons) + ")");
    return {start, start + count};
}

void validate(const MergeJobOptions& o) {
    if (o.shards.empty()) throw UsageError("merge: no shard files given");
    if (o.output.empty())
        throw UsageError(VDB_OPT("output") ": required (the merged .vdb, or with " VDB_OPT(
            "partial") " a .vdbshard)");
    if (o.partial)
        detail::checkOutputExtension(o.output, VDB_OPT("output"), ".vdbshard",
                                     "with " VDB_OPT("partial") " the merge writes a photon shard");
    else
        detail::checkOutputExtension(o.output, VDB_OPT("output"), ".vdb",
                                     "the merged cache is an OpenVDB file");
    for (size_t i = 0; i < o.shards.size(); ++i) {
        for (size_t j = 0; j < i; ++j)
            if (o.shards[i] == o.shards[j] || samePath(o.shards[i], o.shards[j]))
                throw UsageError("merge: " + o.shards[i] + " is given twice" +
                                 (o.shards[i] == o.shards[j] ? "" : " (as " + o.shards[j] + ")"));
        checkNotOverwriting(o.output, VDB_OPT("output"), o.shards[i], "an input shard");
        checkNotOverwriting(o.statsPath, VDB_OPT("stats"), o.shards[i], "an input shard");
    }
    if (!o.statsPath.empty())
        checkNotOverwriting(o.statsPath, VDB_OPT("stats"), o.output,
                            "the file given to " VDB_OPT("output"));
    if (!o.scenePath.empty()) {
        checkNotOverwriting(o.output, VDB_OPT("output"), o.scenePath,
                            "the " VDB_OPT("scene") " file");
        checkNotOverwriting(o.statsPath, VDB_OPT("stats"), o.scenePath,
                            "the " VDB_OPT("scene") " file");
    }
    if (!o.voxels.empty())
        checkNotOverwriting(o.output, VDB_OPT("output"), o.voxels, "the voxels file");
    if (o.partial) {
        if (o.mipLevels)
            throw UsageError(VDB_OPT("mip_levels") ": not with " VDB_OPT(
                "partial") " (a partial merge writes a shard)");
        if (o.file.given())
            throw UsageError(VDB_OPT("grid_style") "/" VDB_OPT("half") ": not with " VDB_OPT(
                "partial") " (a partial merge writes a shard)");
        if (!o.scenePath.empty())
            throw UsageError(VDB_OPT("scene") ": not with " VDB_OPT(
                "partial") " (a partial merge reads no scene)");
        if (!o.voxels.empty())
            throw UsageError(VDB_OPT("voxels") ": not with " VDB_OPT(
                "partial") " (a partial merge writes a shard, no cache)");
    } else if (o.mipLevels.value_or(0) < 0) {
        validateMipLevels(*o.mipLevels, kMaxResolution);
    }
}

namespace detail {

ShardHeader shardHeaderFor(const Scene& scene, const OctreeCache& cache, const BakeJobOptions& o,
                           double radius, const PhotonAccumulator& sums) {
    ShardHeader h;
    h.version = kVersion;
    h.build = buildInfo();
    h.sceneFile = scene.sourcePath;
    h.sceneHash = scene.contentHash();
    h.metersPerUnit = scene.metersPerUnit;
    // The grid as asked for: a voxel size (0: none given) or the resolution.
    h.gridVoxelSize = o.voxelize.grid.voxelSize.value_or(0.0);
    h.gridResolution = o.voxelize.grid.resolutionOrDefault();
    h.voxelSize = cache.voxelSize();
    h.resolution = cache.info.resolution;
    h.layoutHash = cacheLayoutHash(cache);
    h.voxels = cache.voxelCount();
    h.clusters = cache.clusterCount();
    h.photons = o.photons.photons;
    h.seed = o.photons.seed;
    h.maxDepth = o.photons.maxDepth;
    h.radius = radius;
    h.radiusAutomatic = !(o.photons.radius > 0);
    h.irradianceQuantum = sums.irradianceQuantum();
    h.weightQuantum = sums.weightQuantum();
    h.ranges = {{o.photons.first, o.photons.last ? o.photons.last : o.photons.photons}};
    return h;
}

namespace {

using Clock = std::chrono::steady_clock;

// --stats over the scene the shards were baked from: refused by its path (as the shards name it,
// from the current directory). With --partial the merge reads no scene, so it cannot know the
// scene's meshes, material and buffer files: an existing --stats file with the extension of one
// of them is refused as well (the full merge checks them against the loaded scene).
void checkStatsAgainstShardScene(const MergeJobOptions& o, const ShardHeader& h) {
    if (o.statsPath.empty()) return;
    if (o.scenePath.empty())
        checkNotOverwriting(o.statsPath, VDB_OPT("stats"), h.sceneFile, "the shards' scene file");
    if (!o.partial) return;
    std::string ext = std::filesystem::path(o.statsPath).extension().string();
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    static const char* const kSceneFiles[] = {".obj", ".mtl", ".ply", ".gltf",
                                              ".glb", ".bin", ".vdb", ".vdbshard"};
    std::error_code ec;
    if (std::find(std::begin(kSceneFiles), std::end(kSceneFiles), ext) != std::end(kSceneFiles) &&
        std::filesystem::exists(o.statsPath, ec))
        throw UsageError(
            VDB_OPT("stats") ": " + o.statsPath + " exists and is a " + ext +
            " file, not a stats file (a partial merge reads no scene, so it cannot tell "
            "whether it is one of the scene's files); name the stats .json");
}

MergeJobResult mergeLoaded(const MergeJobOptions& o, const JobContext& context,
                           const JobReport& report, Clock::time_point t0) {
    MergeJobResult res;
    MergeJobStats& st = res.stats;
    st.output = o.output;
    st.partial = o.partial;
    st.memoryLimitBytes = context.memoryLimit;
    auto t = Clock::now();
    const std::vector<Input> in = checkInputs(o);
    const ShardHeader& h = in.front().header;
    checkStatsAgainstShardScene(o, h);
    st.shards = in.size();
    st.photons = h.photons;
    for (const Input& x : in) {
        st.photonsMerged += x.header.photonsHeld();
        st.shardBytes += x.bytes;
    }
    report.notice("merging %zu shard%s: %llu of %llu photons, %llu clusters, %s of shards",
                  in.size(), in.size() == 1 ? "" : "s", (unsigned long long)st.photonsMerged,
                  (unsigned long long)h.photons, (unsigned long long)h.clusters,
                  formatBytes(st.shardBytes).c_str());
    OutputGroup outputs(context.interrupter);
    // One accumulator and one chunk of one shard (plus its compressed bytes).
    const uint64_t sumsBytes = h.clusters * PhotonAccumulator::kBytesPerCluster;
    constexpr uint64_t kChunkBuffers = uint64_t(9) << 20;
    if (o.partial) {
        st.memoryEstimateBytes =
            checkBudget(context.memoryLimit, sumsBytes + kChunkBuffers,
                        "photon sums of " + std::to_string(h.clusters) + " clusters");
        reportMemory(report, st.memoryEstimateBytes, context.memoryLimit, "RSS now + photon sums");
        st.seconds.load = secondsSince(t);
        t = Clock::now();
        const PhotonAccumulator acc = sumInputs(in, context.interrupter);
        st.seconds.read = secondsSince(t);
        report.stage("read+add", st.seconds.read);
        ShardHeader out = h;
        out.ranges.clear();
        out.mergedFrom.clear();
        for (const Input& x : in) {
            out.ranges.insert(out.ranges.end(), x.header.ranges.begin(), x.header.ranges.end());
            out.mergedFrom.push_back({x.path, x.header.ranges});
        }
        out.ranges = joinRanges(out.ranges);
        st.seconds.write = writeReported(
            o.output, report, [&] { saveShard(out, acc, o.output, context.interrupter, &outputs); },
            outputs, &st.fileBytes);
        st.ranges = out.ranges;
        st.voxels = size_t(h.voxels);
        st.clusters = size_t(h.clusters);
        res.header = out;
    } else {
        const std::string scenePath = o.scenePath.empty() ? h.sceneFile : o.scenePath;
        if (o.scenePath.empty() && !std::filesystem::exists(scenePath))
            throw InputError(
                in.front().path + ": its scene " + scenePath +
                " is not found from the current directory; give " VDB_OPT("scene") " PATH");
        const Scene scene = loadJobScene(scenePath, context, report);
        if (scene.contentHash() != h.sceneHash)
            throw InputError(scenePath + ": not the scene the shards were baked from (scene hash " +
                             hex64(scene.contentHash()) + ", shards " + hex64(h.sceneHash) + ")");
        VoxelizeJobOptions vo;
        if (h.gridVoxelSize != 0.0)
            vo.grid.voxelSize = h.gridVoxelSize;
        else
            vo.grid.resolution = h.gridResolution;
        vo.mipLevels = o.mipLevels;
        vo.file = o.file;
        vo.output = o.output;
        checkOutputsAgainstScene({{o.output, VDB_OPT("output")}, {o.statsPath, VDB_OPT("stats")}},
                                 scene);
        checkMipLevels(vo, scene);
        const LightSet lights(scene);
        // The voxelize job's estimate (voxelization, MIP levels, the cache write) plus the
        // accumulator and one chunk of one shard, which live beside the voxelized cache (the
        // accumulator's memory stays in the arena after it is freed). Cornell box at 256:
        // estimated 557 MB, peak RSS 543 MB; at 1024: 6.41 GB, 6.30 GB.
        OctreeWork work;
        work.save = true;
        work.threads = jobThreads();
        work.voxels = o.voxels;
        const MemoryEstimate est =
            estimateBakeMemory(scene, vo.grid, o.mipLevels.value_or(0), work);
        st.memoryEstimateBytes =
            checkBudget(context.memoryLimit, est.bytes + sumsBytes + kChunkBuffers,
                        "voxel cache " + est.describe() + " and photon sums");
        reportMemory(report, st.memoryEstimateBytes, context.memoryLimit,
                     "RSS now + voxel cache " + est.describe() + " and the photon sums");
        st.seconds.load = secondsSince(t0);
        t = Clock::now();
        std::vector<openvdb::Vec3f> albedo;
        VoxelizeStats vst;
        // --voxels: the shards' grid is checked below by the layout, not against the options.
        auto cache = std::make_unique<OctreeCache>(
            o.voxels.empty()
                ? voxelizeReported(scene, vo.grid, vst, report, context, &albedo)
                : loadVoxelsReported(o.voxels, scene, VoxelizeOptions{}, vst, report, &albedo));
        st.seconds.voxelize = secondsSince(t);
        // The voxelization, and so the quanta, must be the shards'.
        const uint64_t layout = cacheLayoutHash(*cache);
        const glm::dvec3 power = lights.totalPower();
        // The quanta only (no sums: a second accumulator of 64 bytes per cluster, zeroed, was
        // held beside the one the shards are added into).
        const PhotonAccumulator steps =
            PhotonAccumulator::forCache(*cache, power.x + power.y + power.z, false);
        if (layout != h.layoutHash || cache->clusterCount() != h.clusters)
            throw InputError(
                (o.voxels.empty() ? scenePath + ": voxelizes to" : o.voxels + ": holds") +
                " another layout than the shards' (layout hash " + hex64(layout) + ", " +
                std::to_string(cache->clusterCount()) + " clusters; shards " + hex64(h.layoutHash) +
                ", " + std::to_string(h.clusters) + ")");
        if (steps.irradianceQuantum() != h.irradianceQuantum ||
            steps.weightQuantum() != h.weightQuantum)
            throw InputError(scenePath + ": its fixed-point steps differ from the shards'");
        t = Clock::now();
        {
            // Freed before the MIP levels and the write, as the bake frees its accumulators.
            const PhotonAccumulator acc = sumInputs(in, context.interrupter);
            st.seconds.read = secondsSince(t);
            report.stage("read+add", st.seconds.read);
            writeIrradiance(acc, h.photons, *cache);
        }
        cache->info.photons = h.photons;
        cache->info.radius = h.radius;
        cache->info.seed = h.seed;
        cache->info.maxDepth = h.maxDepth;
        cache->info.sceneFile = h.sceneFile;  // as the shards' bakes were given it
        st.seconds.mip = buildMipsReported(*cache, o.mipLevels.value_or(0), report);
        CacheWriteOptions w = fileOptions(vo, context, &albedo, outputs);
        w.extraMetadata.push_back({"merged_shards", shardList(in)});
        st.seconds.write = writeReported(
            o.output, report, [&] { saveCache(*cache, o.output, w); }, outputs, &st.fileBytes);
        st.scene = scenePath;
        st.ranges = {{0, h.photons}};
        st.voxels = cache->voxelCount();
        st.clusters = cache->clusterCount();
        st.mipLevels = cache->mipLevelCount();
        res.cache = std::move(cache);
        res.header = h;
    }
    st.threads = jobThreads();
    st.seconds.total = secondsSince(t0);
    report.stage("total", st.seconds.total);
    st.peakRssBytes = peakRssBytes();
    if (!o.statsPath.empty())
        writeFileAtomic(o.statsPath, statsJson(st), context.interrupter, &outputs);
    outputs.commit();
    return res;
}

}  // namespace
}  // namespace detail

MergeJobResult mergeJob(const MergeJobOptions& options, const JobContext& context) {
    using namespace detail;
    return runJob(
        context,
        [&] {
            validate(options);
            checkWritable(options.output, VDB_OPT("output"));
            if (!options.statsPath.empty()) checkWritable(options.statsPath, VDB_OPT("stats"));
        },
        [&](Clock::time_point t0, const JobReport& report) {
            return mergeLoaded(options, context, report, t0);
        });
}

}  // namespace vdb_bake
