// Photon shard files (vdbio/shard_file.h) through the library: the header and the int64 sums
// round trip (across two Blosc chunks), the bytes follow docs/CACHE_FORMAT.md's layout and are
// the same for the same input, every damaged or foreign file is refused with an InputError naming
// the file (by its message), and the header comparison a merge makes refuses another layout
// (cacheLayoutHash) and every other field that changes the bits.
#include "vdb_bake/vdbio/shard_file.h"

#include <sys/stat.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test_util.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
void writeBytes(const std::string& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}
uint32_t u32At(const std::string& b, size_t at) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= uint32_t(uint8_t(b[at + size_t(i)])) << (8 * i);
    return v;
}
uint64_t u64At(const std::string& b, size_t at) {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= uint64_t(uint8_t(b[at + size_t(i)])) << (8 * i);
    return v;
}
void putU64At(std::string& b, size_t at, uint64_t v) {
    for (int i = 0; i < 8; ++i) b[at + size_t(i)] = char((v >> (8 * i)) & 0xff);
}
// The header hash as docs/CACHE_FORMAT.md defines it: FNV-1a over 64-bit little-endian words,
// then the tail bytes.
uint64_t formatHash(const std::string& s) {
    uint64_t h = 14695981039346656037ull;
    size_t i = 0;
    for (; i + 8 <= s.size(); i += 8) h = (h ^ u64At(s, i)) * 1099511628211ull;
    for (; i < s.size(); ++i) h = (h ^ uint8_t(s[i])) * 1099511628211ull;
    return h;
}
// @p file with its header JSON replaced by @p text and the header hash recomputed: a file whose
// only fault is in the header's fields.
std::string withHeader(const std::string& file, const std::string& text) {
    const uint32_t len = u32At(file, 12);
    std::string out = file.substr(0, 12);
    for (int i = 0; i < 4; ++i) out += char((uint32_t(text.size()) >> (8 * i)) & 0xff);
    out += text;
    std::string hash(8, '\0');
    putU64At(hash, 0, formatHash(text));
    return out + hash + file.substr(16 + len + 8);
}

// Every field set, none to its default, so a field lost or swapped on the way shows.
ShardHeader sampleHeader(uint64_t clusters) {
    ShardHeader h;
    h.version = "9.8.7";
    h.build = buildInfo();
    h.sceneFile = "scenes/room \"1\".json";  // a quote and a blank: JSON-escaped
    h.sceneHash = 0x0123456789abcdefull;
    h.metersPerUnit = 0.001;
    h.gridVoxelSize = 0.0;
    h.gridResolution = 48;
    h.voxelSize = 12.5;
    h.resolution = 47;
    h.layoutHash = 0xfedcba9876543210ull;
    h.voxels = clusters - 3;
    h.clusters = clusters;
    h.photons = 1000000;
    h.seed = 18446744073709551615ull;  // 2^64 - 1: beyond a double's integers
    h.maxDepth = 7;
    h.radius = 1.0 / 3.0;
    h.radiusAutomatic = true;
    h.irradianceQuantum = 1.7e-12;
    h.weightQuantum = 3.3e-9;
    h.ranges = {{0, 1000}, {5000, 250000}};
    h.mergedFrom = {{"a.vdbshard", {{0, 1000}}}, {"b c.vdbshard", {{5000, 250000}}}};
    return h;
}

void expectSameHeader(const ShardHeader& a, const ShardHeader& b) {
    EXPECT_EQ(a.version, b.version);
    EXPECT_EQ(a.build, b.build);
    EXPECT_EQ(a.sceneFile, b.sceneFile);
    EXPECT_EQ(a.sceneHash, b.sceneHash);
    EXPECT_EQ(a.metersPerUnit, b.metersPerUnit);
    EXPECT_EQ(a.gridVoxelSize, b.gridVoxelSize);
    EXPECT_EQ(a.gridResolution, b.gridResolution);
    EXPECT_EQ(a.voxelSize, b.voxelSize);  // exact: JSON keeps a double's 17 digits
    EXPECT_EQ(a.resolution, b.resolution);
    EXPECT_EQ(a.layoutHash, b.layoutHash);
    EXPECT_EQ(a.voxels, b.voxels);
    EXPECT_EQ(a.clusters, b.clusters);
    EXPECT_EQ(a.photons, b.photons);
    EXPECT_EQ(a.seed, b.seed);
    EXPECT_EQ(a.maxDepth, b.maxDepth);
    EXPECT_EQ(a.radius, b.radius);
    EXPECT_EQ(a.radiusAutomatic, b.radiusAutomatic);
    EXPECT_EQ(a.irradianceQuantum, b.irradianceQuantum);
    EXPECT_EQ(a.weightQuantum, b.weightQuantum);
    EXPECT_TRUE(a.ranges == b.ranges);
    ASSERT_EQ(a.mergedFrom.size(), b.mergedFrom.size());
    for (size_t i = 0; i < a.mergedFrom.size(); ++i) {
        EXPECT_EQ(a.mergedFrom[i].file, b.mergedFrom[i].file);
        EXPECT_TRUE(a.mergedFrom[i].ranges == b.mergedFrom[i].ranges);
    }
    EXPECT_EQ(headerDifference(a, b), "");
}

// Sums of @p clusters clusters: pseudo-random values in [-2^61, 2^61] (so doubling them cannot
// overflow), every tenth value 0 (as unlit back sides are).
PhotonAccumulator sampleSums(const ShardHeader& h, uint64_t seed) {
    PhotonAccumulator acc(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int64_t> value(-(int64_t(1) << 61), int64_t(1) << 61);
    std::vector<int64_t> v(size_t(h.clusters) * PhotonAccumulator::kSlots);
    for (size_t i = 0; i < v.size(); ++i) v[i] = i % 10 == 3 ? 0 : value(rng);
    EXPECT_EQ(acc.addChecked(0, v.data(), v.size()), SIZE_MAX);
    return acc;
}

void expectInputError(const std::function<void()>& f, const std::string& message) {
    try {
        f();
        ADD_FAILURE() << "no error; expected: " << message;
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), message);
    }
}

TEST(ShardFile, HeaderAndSumsRoundTripAcrossChunks) {
    test::TempDir dir;
    // 70000 clusters: 560000 values, two chunks of at most 524288.
    const ShardHeader h = sampleHeader(70000);
    const PhotonAccumulator sums = sampleSums(h, 5);
    const std::string path = dir.path("s.vdbshard");
    const uint64_t bytes = saveShard(h, sums, path);
    EXPECT_EQ(bytes, std::filesystem::file_size(path));
    EXPECT_TRUE(isShardFile(path));
    ShardReader r(path);
    EXPECT_EQ(r.fileBytes(), bytes);
    expectSameHeader(r.header(), h);
    EXPECT_EQ(r.header().photonsHeld(), 1000u + 245000u);
    // addTo adds: into sums already holding the file's, every value doubles.
    PhotonAccumulator twice = sampleSums(h, 5);
    r.addTo(twice);
    PhotonAccumulator fresh(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    ShardReader(path).addTo(fresh);
    EXPECT_TRUE(fresh == sums);
    for (size_t c : {size_t(0), size_t(65535), size_t(65536), size_t(69999)})  // both chunks
        for (int k = 0; k < PhotonAccumulator::kSlots; ++k)
            EXPECT_EQ(twice.sums(c)[k], 2 * sums.sums(c)[k]) << "cluster " << c << " slot " << k;

    // The layout of docs/CACHE_FORMAT.md.
    const std::string b = readBytes(path);
    EXPECT_EQ(b.substr(0, 8), "VDBSHARD");
    EXPECT_EQ(u32At(b, 8), kShardFormatVersion);
    const uint32_t len = u32At(b, 12);
    const std::string text = b.substr(16, len);
    EXPECT_EQ(text, headerJson(h));
    const nlohmann::json j = nlohmann::json::parse(text);
    EXPECT_EQ(j.dump(), text) << "keys sorted, no blanks";
    EXPECT_EQ(j["format"], "vdb_bake photon shard");
    EXPECT_EQ(j["layout_hash"], "fedcba9876543210");
    EXPECT_EQ(j["photons_held"], 246000u);
    EXPECT_EQ(u64At(b, 16 + len), formatHash(text));
    EXPECT_EQ(u64At(b, 16 + len + 8), 560000u);
    EXPECT_EQ(u32At(b, 16 + len + 16), 2u);
    const size_t chunk1 = 16 + len + 20;
    EXPECT_EQ(u32At(b, chunk1), 524288u * 8u);
    const size_t chunk2 = chunk1 + 16 + u32At(b, chunk1 + 4);
    EXPECT_EQ(u32At(b, chunk2), (560000u - 524288u) * 8u);
    EXPECT_EQ(chunk2 + 16 + u32At(b, chunk2 + 4) + 8, b.size());
    EXPECT_EQ(b.substr(b.size() - 8), "SHARDEND");
}

TEST(ShardFile, TheSameInputWritesTheSameBytes) {
    test::TempDir dir;
    const ShardHeader h = sampleHeader(3000);
    const PhotonAccumulator sums = sampleSums(h, 9);
    saveShard(h, sums, dir.path("a.vdbshard"));
    saveShard(h, sums, dir.path("b.vdbshard"));  // another name: the file holds no own path
    const std::string a = readBytes(dir.path("a.vdbshard"));
    EXPECT_GT(a.size(), 1000u);
    EXPECT_EQ(readBytes(dir.path("b.vdbshard")), a);
    writeBytes(dir.path("a.vdbshard"), "garbage of a killed task");
    saveShard(h, sums, dir.path("a.vdbshard"));  // rewritten in place
    EXPECT_EQ(readBytes(dir.path("a.vdbshard")), a);
    // The comparison sees a difference in one sum, and in the header.
    PhotonAccumulator other = sampleSums(h, 9);
    const int64_t one = 1;
    other.addChecked(2999 * PhotonAccumulator::kSlots + 7, &one, 1);
    saveShard(h, other, dir.path("c.vdbshard"));
    EXPECT_NE(readBytes(dir.path("c.vdbshard")), a);
    ShardHeader h2 = h;
    h2.seed = 4;
    saveShard(h2, sums, dir.path("d.vdbshard"));
    EXPECT_NE(readBytes(dir.path("d.vdbshard")), a);
}

TEST(ShardFile, DamagedAndForeignFilesAreRefusedNamingTheFile) {
    test::TempDir dir;
    ShardHeader h = sampleHeader(1000);  // 8000 values: one chunk
    h.mergedFrom.clear();
    const std::string good = dir.path("good.vdbshard");
    saveShard(h, sampleSums(h, 2), good);
    const std::string g = readBytes(good);
    const std::string bad = dir.path("bad.vdbshard");
    auto opening = [&](const std::string& bytes, const std::string& message) {
        writeBytes(bad, bytes);
        expectInputError([&] { ShardReader r(bad); }, bad + ": " + message);
    };
    auto reading = [&](const std::string& bytes, const std::string& message) {
        writeBytes(bad, bytes);
        ShardReader r(bad);  // the header is intact
        PhotonAccumulator acc(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
        expectInputError([&] { r.addTo(acc); }, bad + ": " + message);
    };
    const uint32_t len = u32At(g, 12);
    const size_t chunk = 16 + len + 20;

    expectInputError([&] { ShardReader r(dir.path("missing.vdbshard")); },
                     dir.path("missing.vdbshard") + ": cannot open: No such file or directory");
    expectInputError([&] { ShardReader r(dir.path("")); }, dir.path("") + ": not a regular file");
    opening("", "not a vdb_bake photon shard (no VDBSHARD magic)");
    opening("not a shard at all, but long enough", "not a vdb_bake photon shard (no VDBSHARD magic)");
    std::string version = g;
    version[8] = 2;
    opening(version, "shard format version 2, this vdb_bake reads version 1");
    opening(g.substr(0, 40), "truncated shard file (header)");
    opening(g.substr(0, 16 + len + 19), "truncated shard file (header)");
    std::string header = g;
    header[30] ^= 0x01;
    opening(header, "corrupt shard header (hash mismatch)");
    std::string count = g;
    putU64At(count, 16 + len + 8, 8008);
    opening(count, "corrupt shard file (value count 8008 for 1000 clusters)");
    // Header fields, with a valid hash.
    nlohmann::json j = nlohmann::json::parse(g.substr(16, len));
    auto edited = [&](const std::function<void(nlohmann::json&)>& edit) {
        nlohmann::json e = j;
        edit(e);
        return withHeader(g, e.dump());
    };
    opening(withHeader(g, "{\"format\": "), "shard header is not valid JSON (corrupt file)");
    opening(edited([](nlohmann::json& e) { e.erase("seed"); }), "shard header has no field 'seed'");
    opening(edited([](nlohmann::json& e) { e["seed"] = "3"; }),
            "shard header has a field of the wrong type (corrupt file)");
    opening(edited([](nlohmann::json& e) { e["layout_hash"] = "fedcba987654321"; }),
            "shard header field 'layout_hash' is not a 16-digit hex hash");
    opening(edited([](nlohmann::json& e) { e["photon_ranges"] = nlohmann::json::array(); }),
            "shard header: no photon range");
    opening(edited([](nlohmann::json& e) { e["photon_ranges"] = nlohmann::json::parse("[[5, 5]]"); }),
            "shard header: empty photon range [5, 5)");
    opening(edited([](nlohmann::json& e) {
                e["photon_ranges"] = nlohmann::json::parse("[[0, 10], [9, 20]]");
            }),
            "shard header: photon ranges overlap or are not sorted");
    opening(edited([](nlohmann::json& e) {
                e["photon_ranges"] = nlohmann::json::parse("[[0, 1000001]]");
            }),
            "shard header: photon range [0, 1000001) beyond its 1000000 photons");
    opening(edited([](nlohmann::json& e) { e["clusters"] = (uint64_t(1) << 40) + 1; }),
            "shard header: implausible cluster count 1099511627777");
    // The sums.
    std::string flipped = g;
    flipped[g.size() - 100] ^= 0x10;  // inside the compressed bytes
    reading(flipped, "corrupt shard file (chunk 1 of 1): its sums do not match their hash");
    std::string hash = g;
    hash[chunk + 8] ^= 0x01;  // the chunk's hash of its raw bytes
    reading(hash, "corrupt shard file (chunk 1 of 1): its sums do not match their hash");
    std::string raw = g;
    raw[chunk] ^= 0x08;  // its raw byte count
    reading(raw, "corrupt shard file (chunk 1 of 1)");
    reading(g.substr(0, chunk + 10), "truncated shard file (chunk 1 of 1)");
    reading(g.substr(0, g.size() - 9), "truncated shard file (chunk 1 of 1)");
    reading(g.substr(0, g.size() - 1), "truncated shard file (no SHARDEND after the last chunk)");
    reading(g + "x", "corrupt shard file (bytes after SHARDEND)");
    // The intact file still reads (the edits above were made on copies).
    PhotonAccumulator acc(size_t(h.clusters), h.irradianceQuantum, h.weightQuantum);
    ShardReader(good).addTo(acc);
    EXPECT_TRUE(acc == sampleSums(h, 2));
    // isShardFile: only by the magic, and never blocking on a FIFO.
    EXPECT_FALSE(isShardFile(dir.path("missing.vdbshard")));
    EXPECT_FALSE(isShardFile(dir.write("text.vdbshard", "VDBSHAR")));
    const std::string fifo = dir.path("fifo.vdbshard");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_FALSE(isShardFile(fifo));
    expectInputError([&] { ShardReader r(fifo); }, fifo + ": not a regular file");
}

// A cache of three voxels, as display_grids_test.cpp builds them.
OctreeCache smallCache(double voxelSize = 0.5, openvdb::Vec3d origin = openvdb::Vec3d(1, 2, 3),
                       openvdb::Coord third = openvdb::Coord(0, 1, 0)) {
    OctreeCache cache(voxelSize, origin);
    std::vector<openvdb::Coord> voxels{{0, 0, 0}, {1, 0, 0}, third};
    std::vector<size_t> offsets{0, 1, 2, 4};
    std::vector<Cluster> cl(4);
    cl[0].normal = {0, 0, 1};
    cl[0].area = 0.25f;
    cl[1].normal = {0, 1, 0};
    cl[1].area = 0.25f;
    cl[2].normal = {1, 0, 0};
    cl[2].area = 0.3f;
    cl[3].normal = {0, 0, 1};
    cl[3].area = 0.1f;
    cache.assign(voxels, offsets, cl);
    return cache;
}

TEST(ShardFile, LayoutHashSeesTheVoxelizationAndNotTheLight) {
    const uint64_t ref = cacheLayoutHash(smallCache());
    EXPECT_EQ(cacheLayoutHash(smallCache()), ref);  // built again
    OctreeCache lit = smallCache();
    lit.clusters()[1].irradiance[kFront] = {1, 2, 3};
    lit.clusters()[1].weight[kBack] = 4.f;
    EXPECT_EQ(cacheLayoutHash(lit), ref) << "irradiance is not layout";
    EXPECT_NE(cacheLayoutHash(smallCache(0.25)), ref) << "voxel size";
    EXPECT_NE(cacheLayoutHash(smallCache(0.5, openvdb::Vec3d(1, 2, 3.5))), ref) << "origin";
    EXPECT_NE(cacheLayoutHash(smallCache(0.5, openvdb::Vec3d(1, 2, 3), openvdb::Coord(0, 2, 0))), ref)
        << "a voxel";
    OctreeCache normal = smallCache();
    normal.clusters()[2].normal = {0.f, 1.f, 0.f};
    EXPECT_NE(cacheLayoutHash(normal), ref) << "a normal";
    OctreeCache area = smallCache();
    area.clusters()[3].area = std::nextafter(0.1f, 1.f);
    EXPECT_NE(cacheLayoutHash(area), ref) << "an area, by one ulp";
}

// What a merge compares (merge_job.cpp checkInputs): every field that changes the bits, named,
// first difference first; not the scene path, the ranges or the inputs of a partial merge.
TEST(ShardFile, HeaderDifferenceNamesTheFirstFieldThatDiffers) {
    ShardHeader a = sampleHeader(500);
    a.irradianceQuantum = 0.25;  // short in %.17g
    a.weightQuantum = 0.125;
    struct Case {
        std::function<void(ShardHeader&)> edit;
        std::string message;
    };
    const std::vector<Case> cases = {
        {[](ShardHeader& h) { h.version = "9.8.8"; }, "vdb_bake_version 9.8.8 vs 9.8.7"},
        {[](ShardHeader& h) { h.build = "other cc"; }, "build 'other cc' vs '" + buildInfo() + "'"},
        {[](ShardHeader& h) { h.sceneHash = 1; }, "scene_hash 0000000000000001 vs 0123456789abcdef"},
        {[](ShardHeader& h) { h.metersPerUnit = 1.0; }, "meters_per_unit 1 vs 0.001"},
        {[](ShardHeader& h) { h.gridVoxelSize = 0.5; }, "grid_voxel_size (voxel_size) 0.5 vs 0"},
        {[](ShardHeader& h) { h.resolution = 48; },
         "resolution (resolution) 48 (voxel 12.5) vs 47 (voxel 12.5)"},
        {[](ShardHeader& h) { h.layoutHash = 0xfedcba9876543211ull; },
         "layout_hash fedcba9876543211 vs fedcba9876543210"},
        {[](ShardHeader& h) { h.clusters = 501; }, "clusters 501 vs 500"},
        {[](ShardHeader& h) { h.voxels = 1; }, "voxels 1 vs 497"},
        {[](ShardHeader& h) { h.photons = 2000000; }, "photons (photons) 2000000 vs 1000000"},
        {[](ShardHeader& h) { h.seed = 0; }, "seed (seed) 0 vs 18446744073709551615"},
        {[](ShardHeader& h) { h.maxDepth = 8; }, "max_depth (max_depth) 8 vs 7"},
        {[](ShardHeader& h) { h.radius = 0.5; }, "radius (radius) 0.5 vs 0.33333333333333331"},
        {[](ShardHeader& h) { h.irradianceQuantum = 0.5; }, "irradiance_quantum 0.5 vs 0.25"},
        {[](ShardHeader& h) { h.weightQuantum = 0.0625; }, "weight_quantum 0.0625 vs 0.125"},
        // Several: the first in the order above.
        {[](ShardHeader& h) {
             h.seed = 5;
             h.layoutHash = 7;
         },
         "layout_hash 0000000000000007 vs fedcba9876543210"},
    };
    for (const Case& c : cases) {
        ShardHeader b = a;
        c.edit(b);
        // Options in the text are marked for each front end's spelling (util/error.h); plain
        // names here, as an error's what() gives them.
        EXPECT_EQ(spellOptions(headerDifference(b, a), [](const std::string& n) { return n; }), c.message);
    }
    ShardHeader same = a;
    same.sceneFile = "elsewhere/room.json";  // the same scene named from another directory
    same.ranges = {{1000, 5000}};
    same.mergedFrom.clear();
    EXPECT_EQ(headerDifference(same, a), "");
}

}  // namespace
}  // namespace vdb_bake
