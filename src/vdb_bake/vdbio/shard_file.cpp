#include "vdb_bake/vdbio/shard_file.h"

#include <blosc.h>

#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

constexpr char kEndMagic[9] = "SHARDEND";
// Values per chunk: 4 MiB of raw sums. A chunk is what the reader holds besides the accumulator.
constexpr size_t kChunkValues = size_t(1) << 19;
// Blosc: zstd at level 1 over byte-shuffled int64s (sums of one cluster's slots share their high
// bytes); one internal thread, so the bytes do not depend on the machine.
constexpr int kClevel = 1;
constexpr const char* kCodec = "zstd";
constexpr size_t kMaxHeaderBytes = size_t(64) << 20;

// FNV-1a over 64-bit words (then the tail bytes): fast enough for hundreds of MiB of sums. Not
// scene.h's hashBytes (FNV-1a byte by byte): the shard format fixes this one.
uint64_t hashWords(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    uint64_t h = 14695981039346656037ull;
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        uint64_t w;
        std::memcpy(&w, p + i, 8);
        h = (h ^ w) * 1099511628211ull;
    }
    for (; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    return h;
}

struct Hasher {
    uint64_t h = 14695981039346656037ull;
    template <typename T>
    void pod(const T& v) {
        unsigned char b[sizeof(T)];
        std::memcpy(b, &v, sizeof(T));
        for (unsigned char c : b) h = (h ^ c) * 1099511628211ull;
    }
};

std::string hex64(uint64_t v) {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016" PRIx64, v);
    return buf;
}

uint64_t parseHex64(const std::string& s, const std::string& path, const char* key) {
    if (s.size() != 16 || s.find_first_not_of("0123456789abcdef") != std::string::npos)
        throw InputError(path + ": shard header field '" + key + "' is not a 16-digit hex hash");
    return std::stoull(s, nullptr, 16);
}

void putU32(std::string& out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out += char((v >> (8 * i)) & 0xff);
}
void putU64(std::string& out, uint64_t v) {
    for (int i = 0; i < 8; ++i) out += char((v >> (8 * i)) & 0xff);
}
uint32_t getU32(const unsigned char* p) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= uint32_t(p[i]) << (8 * i);
    return v;
}
uint64_t getU64(const unsigned char* p) {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= uint64_t(p[i]) << (8 * i);
    return v;
}

nlohmann::json rangesJson(const std::vector<PhotonRange>& ranges) {
    nlohmann::json a = nlohmann::json::array();
    for (const PhotonRange& r : ranges) a.push_back({r.first, r.last});
    return a;
}

std::vector<PhotonRange> rangesFromJson(const nlohmann::json& a, const std::string& path) {
    std::vector<PhotonRange> out;
    for (const auto& r : a) {
        if (!r.is_array() || r.size() != 2 || !r[0].is_number_unsigned() ||
            !r[1].is_number_unsigned())
            throw InputError(path + ": shard header: a photon range is not [first, last]");
        out.push_back({r[0].get<uint64_t>(), r[1].get<uint64_t>()});
        if (out.back().first >= out.back().last)
            throw InputError(path + ": shard header: empty photon range " +
                             formatRange(out.back()));
        if (out.size() > 1 && out[out.size() - 2].last > out.back().first)
            throw InputError(path + ": shard header: photon ranges overlap or are not sorted");
    }
    if (out.empty()) throw InputError(path + ": shard header: no photon range");
    return out;
}

ShardHeader headerFromJson(const std::string& text, const std::string& path) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(text);
    } catch (const std::exception&) {
        throw InputError(path + ": shard header is not valid JSON (corrupt file)");
    }
    auto field = [&](const char* key) -> const nlohmann::json& {
        if (!j.is_object() || !j.contains(key))
            throw InputError(path + ": shard header has no field '" + key + "'");
        return j.at(key);
    };
    ShardHeader h;
    try {
        h.version = field("vdb_bake_version").get<std::string>();
        h.build = field("build").get<std::string>();
        h.sceneFile = field("scene_file").get<std::string>();
        h.sceneHash = parseHex64(field("scene_hash").get<std::string>(), path, "scene_hash");
        h.metersPerUnit = field("meters_per_unit").get<double>();
        h.gridVoxelSize = field("grid_voxel_size").get<double>();
        h.gridResolution = field("grid_resolution").get<int>();
        h.voxelSize = field("voxel_size").get<double>();
        h.resolution = field("resolution").get<int>();
        h.layoutHash = parseHex64(field("layout_hash").get<std::string>(), path, "layout_hash");
        h.voxels = field("voxels").get<uint64_t>();
        h.clusters = field("clusters").get<uint64_t>();
        h.photons = field("photons").get<uint64_t>();
        h.seed = field("seed").get<uint64_t>();
        h.maxDepth = field("max_depth").get<int>();
        h.radius = field("radius").get<double>();
        h.radiusAutomatic = field("radius_automatic").get<bool>();
        h.irradianceQuantum = field("irradiance_quantum").get<double>();
        h.weightQuantum = field("weight_quantum").get<double>();
        h.ranges = rangesFromJson(field("photon_ranges"), path);
        for (const auto& s : field("merged_from"))
            h.mergedFrom.push_back(
                {s.at("file").get<std::string>(), rangesFromJson(s.at("photon_ranges"), path)});
    } catch (const InputError&) {
        throw;
    } catch (const std::exception&) {
        throw InputError(path + ": shard header has a field of the wrong type (corrupt file)");
    }
    if (h.ranges.back().last > h.photons)
        throw InputError(path + ": shard header: photon range " + formatRange(h.ranges.back()) +
                         " beyond its " + std::to_string(h.photons) + " photons");
    if (h.clusters > (uint64_t(1) << 40))
        throw InputError(path + ": shard header: implausible cluster count " +
                         std::to_string(h.clusters));
    return h;
}

}  // namespace

std::string formatRange(const PhotonRange& r) {
    return "[" + std::to_string(r.first) + ", " + std::to_string(r.last) + ")";
}

uint64_t ShardHeader::photonsHeld() const {
    uint64_t n = 0;
    for (const PhotonRange& r : ranges) n += r.count();
    return n;
}

std::string buildInfo() {
    std::string s;
#if defined(__clang__)
    s = "clang " __clang_version__;
#elif defined(__GNUC__)
    s = "gcc " __VERSION__;
#else
    s = "unknown compiler";
#endif
#if defined(__x86_64__)
    s += ", x86-64";
#elif defined(__aarch64__)
    s += ", aarch64";
#endif
#ifdef __SSE2__
    s += " sse2";
#endif
#ifdef __SSE4_2__
    s += " sse4.2";
#endif
#ifdef __AVX__
    s += " avx";
#endif
#ifdef __AVX2__
    s += " avx2";
#endif
#ifdef __FMA__
    s += " fma";
#endif
#ifdef __AVX512F__
    s += " avx512f";
#endif
#ifdef __FAST_MATH__
    s += " fast-math";
#endif
    return s;
}

uint64_t cacheLayoutHash(const OctreeCache& cache) {
    Hasher f;
    const openvdb::Vec3d origin = cache.transform().indexToWorld(openvdb::Vec3d(0.0));
    f.pod(cache.voxelSize());
    for (int k = 0; k < 3; ++k) f.pod(origin[k]);
    for (auto it = cache.indexGrid().cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord();
        f.pod(c.x());
        f.pod(c.y());
        f.pod(c.z());
        f.pod(int32_t(*it));
    }
    for (const Cluster& c : cache.clusters()) {
        for (int k = 0; k < 3; ++k) f.pod(c.normal[k]);
        f.pod(c.area);
        f.pod(c.next);
    }
    const ClusterPieces& p = cache.pieces();
    f.pod(p.groups.size());
    for (const PieceGroup& g : p.groups) {
        f.pod(g.first);
        f.pod(g.count);
        f.pod(g.planeBegin);
        f.pod(g.planeCount);
        f.pod(g.pieceBegin);
    }
    for (const auto& q : p.planes)
        for (int k = 0; k < 4; ++k) f.pod(q[k]);
    for (uint32_t m : p.masks) f.pod(m);
    for (const auto& q : p.points)
        for (int k = 0; k < 3; ++k) f.pod(q[k]);
    return f.h;
}

std::string headerDifference(const ShardHeader& a, const ShardHeader& b) {
    auto num = [](double v) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g", v);
        return std::string(buf);
    };
    auto diff = [](const std::string& field, const std::string& x, const std::string& y) {
        return field + " " + x + " vs " + y;
    };
    if (a.version != b.version) return diff("vdb_bake_version", a.version, b.version);
    if (a.build != b.build) return diff("build", "'" + a.build + "'", "'" + b.build + "'");
    if (a.sceneHash != b.sceneHash)
        return diff("scene_hash", hex64(a.sceneHash), hex64(b.sceneHash));
    if (a.metersPerUnit != b.metersPerUnit)
        return diff("meters_per_unit", num(a.metersPerUnit), num(b.metersPerUnit));
    if (a.gridVoxelSize != b.gridVoxelSize)
        return diff("grid_voxel_size (" VDB_OPT("voxel_size") ")", num(a.gridVoxelSize),
                    num(b.gridVoxelSize));
    if (a.voxelSize != b.voxelSize || a.resolution != b.resolution)
        return diff("resolution (" VDB_OPT("resolution") ")",
                    std::to_string(a.resolution) + " (voxel " + num(a.voxelSize) + ")",
                    std::to_string(b.resolution) + " (voxel " + num(b.voxelSize) + ")");
    if (a.layoutHash != b.layoutHash)
        return diff("layout_hash", hex64(a.layoutHash), hex64(b.layoutHash));
    if (a.clusters != b.clusters)
        return diff("clusters", std::to_string(a.clusters), std::to_string(b.clusters));
    if (a.voxels != b.voxels)
        return diff("voxels", std::to_string(a.voxels), std::to_string(b.voxels));
    if (a.photons != b.photons)
        return diff("photons (" VDB_OPT("photons") ")", std::to_string(a.photons),
                    std::to_string(b.photons));
    if (a.seed != b.seed)
        return diff("seed (" VDB_OPT("seed") ")", std::to_string(a.seed), std::to_string(b.seed));
    if (a.maxDepth != b.maxDepth)
        return diff("max_depth (" VDB_OPT("max_depth") ")", std::to_string(a.maxDepth),
                    std::to_string(b.maxDepth));
    if (a.radius != b.radius)
        return diff("radius (" VDB_OPT("radius") ")", num(a.radius), num(b.radius));
    if (a.irradianceQuantum != b.irradianceQuantum)
        return diff("irradiance_quantum", num(a.irradianceQuantum), num(b.irradianceQuantum));
    if (a.weightQuantum != b.weightQuantum)
        return diff("weight_quantum", num(a.weightQuantum), num(b.weightQuantum));
    return "";
}

std::string headerJson(const ShardHeader& h) {
    nlohmann::json j;
    j["format"] = "vdb_bake photon shard";
    j["vdb_bake_version"] = h.version;
    j["build"] = h.build;
    j["scene_file"] = h.sceneFile;
    j["scene_hash"] = hex64(h.sceneHash);
    j["meters_per_unit"] = h.metersPerUnit;
    j["grid_voxel_size"] = h.gridVoxelSize;
    j["grid_resolution"] = h.gridResolution;
    j["voxel_size"] = h.voxelSize;
    j["resolution"] = h.resolution;
    j["layout_hash"] = hex64(h.layoutHash);
    j["voxels"] = h.voxels;
    j["clusters"] = h.clusters;
    j["photons"] = h.photons;
    j["seed"] = h.seed;
    j["max_depth"] = h.maxDepth;
    j["radius"] = h.radius;
    j["radius_automatic"] = h.radiusAutomatic;
    j["irradiance_quantum"] = h.irradianceQuantum;
    j["weight_quantum"] = h.weightQuantum;
    j["photon_ranges"] = rangesJson(h.ranges);
    j["photons_held"] = h.photonsHeld();
    nlohmann::json from = nlohmann::json::array();
    for (const ShardSource& s : h.mergedFrom)
        from.push_back({{"file", s.file}, {"photon_ranges", rangesJson(s.ranges)}});
    j["merged_from"] = from;
    j["sums"] =
        "int64 per cluster: irradiance front rgb, back rgb, weight front, back; "
        "blosc " +
        std::string(kCodec) + " level " + std::to_string(kClevel) + ", byte shuffle, chunks of " +
        std::to_string(kChunkValues) + " values";
    return j.dump();
}

uint64_t saveShard(const ShardHeader& header, const PhotonAccumulator& sums,
                   const std::string& path, const Interrupter* interrupter, OutputGroup* group) {
    VDB_BAKE_CHECK(sums.clusters() == header.clusters, "shard header and sums disagree");
    uint64_t written = 0;
    writeOutput(path, interrupter, group, [&](AtomicOutput& out) {
        std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(out.tempPath().c_str(), "wb"),
                                                &std::fclose);
        if (!f) throw InputError(path + ": cannot write: " + std::strerror(errno));
        auto put = [&](const std::string& bytes) {
            if (!bytes.empty() &&
                std::fwrite(bytes.data(), 1, bytes.size(), f.get()) != bytes.size())
                throw InputError(path + ": cannot write: " + std::strerror(errno));
            written += bytes.size();
        };
        const std::string text = headerJson(header);
        std::string head(kShardMagic, 8);
        putU32(head, kShardFormatVersion);
        putU32(head, uint32_t(text.size()));
        head += text;
        putU64(head, hashWords(text.data(), text.size()));
        const uint64_t values = header.clusters * PhotonAccumulator::kSlots;
        const uint64_t chunks = (values + kChunkValues - 1) / kChunkValues;
        putU64(head, values);
        putU32(head, uint32_t(chunks));
        put(head);
        const int64_t* data = values ? sums.sums(0) : nullptr;
        std::string chunk;
        std::vector<char> packed(kChunkValues * 8 + BLOSC_MAX_OVERHEAD);
        for (uint64_t c = 0; c < chunks; ++c) {
            checkInterrupt(interrupter);
            const size_t n = size_t(std::min<uint64_t>(kChunkValues, values - c * kChunkValues));
            const int64_t* src = data + c * kChunkValues;
            // The raw bytes little-endian, as the reader expects (x86-64 and aarch64 are).
            const int stored = blosc_compress_ctx(kClevel, BLOSC_SHUFFLE, 8, n * 8, src,
                                                  packed.data(), packed.size(), kCodec, 0, 1);
            if (stored <= 0) throw InputError(path + ": cannot write: Blosc compression failed");
            chunk.clear();
            putU32(chunk, uint32_t(n * 8));
            putU32(chunk, uint32_t(stored));
            putU64(chunk, hashWords(src, n * 8));
            chunk.append(packed.data(), size_t(stored));
            put(chunk);
        }
        put(std::string(kEndMagic, 8));
        if (std::fflush(f.get()) != 0)
            throw InputError(path + ": cannot write: " + std::strerror(errno));
        out.finish(written);
    });
    return written;
}

bool isShardFile(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
        return false;  // a FIFO's fopen would block
    std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    char magic[8];
    return f && std::fread(magic, 1, 8, f.get()) == 8 && std::memcmp(magic, kShardMagic, 8) == 0;
}

ShardReader::ShardReader(const std::string& path) : mPath(path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        throw InputError(path + ": cannot open: " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) throw InputError(path + ": not a regular file");
    mFileBytes = uint64_t(st.st_size);
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw InputError(path + ": cannot open: " + std::strerror(errno));
    mFile = f;
    unsigned char head[16];
    if (std::fread(head, 1, 16, f) != 16 || std::memcmp(head, kShardMagic, 8) != 0) {
        std::fclose(f);
        mFile = nullptr;
        throw InputError(path + ": not a vdb_bake photon shard (no VDBSHARD magic)");
    }
    auto fail = [&](const std::string& what) {
        std::fclose(f);
        mFile = nullptr;
        throw InputError(path + ": " + what);
    };
    const uint32_t version = getU32(head + 8);
    if (version != kShardFormatVersion)
        fail("shard format version " + std::to_string(version) + ", this vdb_bake reads version " +
             std::to_string(kShardFormatVersion));
    const uint32_t len = getU32(head + 12);
    if (len > kMaxHeaderBytes || 16 + uint64_t(len) + 20 > mFileBytes)
        fail("truncated shard file (header)");
    std::string text(len, '\0');
    unsigned char tail[20];
    if (std::fread(text.data(), 1, len, f) != len || std::fread(tail, 1, 20, f) != 20)
        fail("truncated shard file (header)");
    if (getU64(tail) != hashWords(text.data(), text.size()))
        fail("corrupt shard header (hash mismatch)");
    try {
        mHeader = headerFromJson(text, path);
    } catch (...) {
        std::fclose(f);
        mFile = nullptr;
        throw;
    }
    const uint64_t values = getU64(tail + 8);
    const uint32_t chunks = getU32(tail + 16);
    if (values != mHeader.clusters * PhotonAccumulator::kSlots ||
        chunks != (values + kChunkValues - 1) / kChunkValues)
        fail("corrupt shard file (value count " + std::to_string(values) + " for " +
             std::to_string(mHeader.clusters) + " clusters)");
}

ShardReader::~ShardReader() {
    if (mFile) std::fclose(static_cast<FILE*>(mFile));
}

void ShardReader::addTo(PhotonAccumulator& acc, const Interrupter* interrupter) {
    VDB_BAKE_CHECK(mFile != nullptr, "shard read twice");
    VDB_BAKE_CHECK(acc.clusters() == mHeader.clusters, "accumulator size");
    FILE* f = static_cast<FILE*>(mFile);
    const uint64_t values = mHeader.clusters * PhotonAccumulator::kSlots;
    const uint64_t chunks = (values + kChunkValues - 1) / kChunkValues;
    std::vector<int64_t> raw(size_t(std::min<uint64_t>(values, kChunkValues)));
    std::vector<char> packed;
    for (uint64_t c = 0; c < chunks; ++c) {
        checkInterrupt(interrupter);
        const std::string where =
            " (chunk " + std::to_string(c + 1) + " of " + std::to_string(chunks) + ")";
        unsigned char head[16];
        if (std::fread(head, 1, 16, f) != 16)
            throw InputError(mPath + ": truncated shard file" + where);
        const size_t n = size_t(std::min<uint64_t>(kChunkValues, values - c * kChunkValues));
        const uint32_t rawBytes = getU32(head), stored = getU32(head + 4);
        if (rawBytes != n * 8 || stored > n * 8 + BLOSC_MAX_OVERHEAD ||
            stored < BLOSC_MIN_HEADER_LENGTH)
            throw InputError(mPath + ": corrupt shard file" + where);
        packed.resize(stored);
        if (std::fread(packed.data(), 1, stored, f) != stored)
            throw InputError(mPath + ": truncated shard file" + where);
        size_t nbytes = 0, cbytes = 0, blocksize = 0;
        blosc_cbuffer_sizes(packed.data(), &nbytes, &cbytes, &blocksize);
        if (nbytes != rawBytes || cbytes != stored ||
            blosc_decompress_ctx(packed.data(), raw.data(), n * 8, 1) != int(n * 8) ||
            hashWords(raw.data(), n * 8) != getU64(head + 8))
            throw InputError(mPath + ": corrupt shard file" + where +
                             ": its sums do not match their hash");
        const size_t bad = acc.addChecked(size_t(c * kChunkValues), raw.data(), n);
        if (bad != SIZE_MAX)
            throw InputError(mPath + ": int64 overflow adding the sums of cluster " +
                             std::to_string(bad / PhotonAccumulator::kSlots) + " (slot " +
                             std::to_string(bad % PhotonAccumulator::kSlots) +
                             "): more photons than the fixed-point sums hold");
    }
    char end[8];
    if (std::fread(end, 1, 8, f) != 8 || std::memcmp(end, kEndMagic, 8) != 0)
        throw InputError(mPath + ": truncated shard file (no SHARDEND after the last chunk)");
    if (std::fgetc(f) != EOF)
        throw InputError(mPath + ": corrupt shard file (bytes after SHARDEND)");
    std::fclose(f);
    mFile = nullptr;
}

}  // namespace vdb_bake
