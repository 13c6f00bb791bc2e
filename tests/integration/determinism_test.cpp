// Same inputs and seed => the same bytes at 1 and 2 threads, through the CLI: the baked .vdb, and
// the rendered .exr/.png, in every render mode. The only bytes allowed to differ are the ones that
// identify a write rather than its contents: the 36-character file UUID in the VDB header
// (OpenVDB draws a new one per write), the VDB `command_line` metadata (it holds the output
// path and --threads) and the EXR `capDate` (DateTime) attribute OIIO stamps.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "test_util.h"

namespace vdb_bake {
namespace {

std::string readBytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Blanks the value of every string metadata item @p key (file and per-grid copies): OpenVDB
// writes name (int32 length + bytes), type name ("string"), value (int32 length + bytes).
// Returns how many were blanked.
int blankStringMeta(std::string& b, const std::string& key) {
    const uint32_t klen = uint32_t(key.size());
    std::string pattern(reinterpret_cast<const char*>(&klen), 4);
    pattern += key;
    const uint32_t tlen = 6;
    pattern += std::string(reinterpret_cast<const char*>(&tlen), 4) + "string";
    int n = 0;
    for (size_t at = b.find(pattern); at != std::string::npos; at = b.find(pattern, at + 1)) {
        const size_t len = at + pattern.size();
        uint32_t vlen = 0;
        std::memcpy(&vlen, b.data() + len, 4);
        EXPECT_LT(len + 4 + vlen, b.size());
        std::fill(b.begin() + long(len + 4), b.begin() + long(len + 4 + vlen), 'x');
        ++n;
    }
    return n;
}

// Contents with the per-write identity blanked (see the file comment). Fails the test when the
// expected header layout is not found, so nothing is silently ignored.
std::string contentBytes(const std::string& path) {
    std::string b = readBytes(path);
    const std::string vdbMagic("\x20\x42\x44\x56\0\0\0\0", 8);
    if (b.compare(0, 8, vdbMagic) == 0) {
        // magic (8), file version (4), library major/minor (8), has-grid-offsets (1), UUID (36)
        EXPECT_GT(b.size(), 57u);
        EXPECT_EQ(b[21 + 8], '-') << path << ": no UUID at offset 21";
        std::fill(b.begin() + 21, b.begin() + 57, 'x');
        // The recorded command line names the output and --threads: it differs by design.
        EXPECT_GT(blankStringMeta(b, "command_line"), 0) << path << ": no command_line metadata";
        return b;
    }
    const size_t at = b.find(std::string("capDate\0string\0", 15));
    if (at != std::string::npos) {
        const size_t len = at + 15;
        uint32_t n = 0;
        std::memcpy(&n, b.data() + len, 4);
        EXPECT_LT(len + 4 + n, b.size());
        std::fill(b.begin() + long(len + 4), b.begin() + long(len + 4 + n), 'x');
    }
    return b;
}

uint64_t fnv1a(const std::string& s) {
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

void runOk(const std::string& args) {
    const std::string cmd = test::vdbBakeExe() + " " + args + " --quiet";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

void expectSameContent(const std::string& a, const std::string& b) {
    const std::string ca = contentBytes(a), cb = contentBytes(b);
    ASSERT_FALSE(ca.empty()) << a;
    EXPECT_EQ(ca.size(), cb.size()) << a << " vs " << b;
    EXPECT_EQ(fnv1a(ca), fnv1a(cb)) << a << " vs " << b;
}

TEST(CliDeterminism, BakeAndRenderIdenticalAtOneAndTwoThreads) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    for (int t : {1, 2}) {
        const std::string s = std::to_string(t);
        runOk("bake " + scene + " -o " + dir.path("b" + s + ".vdb") +
              " --resolution 40 --photons 3e4 --seed 7 --threads " + s + " --dump-photons " +
              dir.path("q" + s + ".vdb") + " --dump-limit 20000");
        runOk("render " + scene + " --cache " + dir.path("b" + s + ".vdb") + " -o " + dir.path("g" + s + ".exr") +
              " -o " + dir.path("g" + s + ".png") + " --width 48 --height 40 --spp 2 --gather-rays 8 --seed 7 --threads " + s);
        runOk("render " + scene + " --cache " + dir.path("b" + s + ".vdb") + " -o " + dir.path("d" + s + ".exr") +
              " --mode direct --width 48 --height 40 --spp 2 --threads " + s);
        runOk("render " + scene + " --mode path -o " + dir.path("p" + s + ".exr") +
              " --width 32 --height 32 --spp 2 --path-depth 8 --half --threads " + s);
        runOk("render " + scene + " --cache-backend kdtree-knn --photons 1e4 -o " + dir.path("k" + s + ".exr") +
              " --width 24 --height 24 --spp 1 --gather-rays 4 --knn 16 --threads " + s);
    }
    for (const char* f : {"b%.vdb", "q%.vdb", "g%.exr", "g%.png", "d%.exr", "p%.exr", "k%.exr"}) {
        std::string one = f, two = f;
        one.replace(one.find('%'), 1, "1");
        two.replace(two.find('%'), 1, "2");
        expectSameContent(dir.path(one), dir.path(two));
    }
}

TEST(CliDeterminism, DifferentSeedsDiffer) {
    // Guards the comparison above: it must see a change in the grids.
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    runOk("bake " + scene + " -o " + dir.path("a.vdb") + " --resolution 24 --photons 1e4 --seed 1");
    runOk("bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 24 --photons 1e4 --seed 2");
    EXPECT_NE(fnv1a(contentBytes(dir.path("a.vdb"))), fnv1a(contentBytes(dir.path("b.vdb"))));
}

}  // namespace
}  // namespace vdb_bake
