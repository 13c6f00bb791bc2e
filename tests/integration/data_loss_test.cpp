// Data loss (issue #16): a full file system, a target that is not a regular file, several
// outputs of which a later one fails, the longest legal file name; (issue #28) merge --stats
// over its inputs, a glTF's buffer and texture files as inputs, two names of one output.
// Checked by the files' state: no output, no temporary file, an existing file's bytes unchanged.
//
// The full disk is a small tmpfs mounted in a private mount namespace (`unshare -m`, root only:
// CI runs as root); without that the full-disk tests skip and say why.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_edit.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;

std::string readAll(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

bool canMountTmpfs() {
    static const bool ok = ::geteuid() == 0 &&
                           std::system("unshare -m sh -c 'mount -t tmpfs -o size=4k none /mnt' "
                                       ">/dev/null 2>&1") == 0;
    return ok;
}

struct FullDiskRun {
    int code = -1;
    std::string err;
    std::string listing;  ///< `ls -A` of the full directory after the run (inside the namespace)
    std::string kept;     ///< contents of DIR/kept.vdb after the run
};

// Mounts a 256 KiB tmpfs on @p full (a private mount, gone when the command ends), runs @p setup
// there (no single quotes in it), fills what is left of it but @p freeBytes, runs `vdb_bake ARGS` (FULL in ARGS is the
// mount point) and reports the exit code, stderr and the directory's listing.
FullDiskRun runOnFullDisk(const test::TempDir& dir, const std::string& args, size_t freeBytes = 0,
                          const std::string& setup = "true") {
    const std::string full = dir.path("full");
    std::filesystem::create_directories(full);
    std::string a = args;
    for (size_t at; (at = a.find("FULL")) != std::string::npos;) a.replace(at, 4, full);
    const std::string script =
        "mount -t tmpfs -o size=256k none " + full + " && cd " + full + " && " + setup +
        " && cd - >/dev/null && head -c $((256*1024 - " + std::to_string(freeBytes) + ")) /dev/zero > " +
        full + "/.fill 2>/dev/null; " + test::vdbBakeExe() + " " + a + " >/dev/null 2>" +
        dir.path("err.txt") + "; echo $? > " + dir.path("rc.txt") + "; rm -f " + full + "/.fill; ls -A " +
        full + " > " + dir.path("ls.txt") + "; cat " + full + "/kept.vdb > " + dir.path("kept.txt") + " 2>/dev/null; true";
    const int status = std::system(("unshare -m sh -c " + quoted(script)).c_str());
    EXPECT_EQ(status, 0) << script;
    FullDiskRun r;
    r.code = std::stoi(readAll(dir.path("rc.txt")));
    r.err = readAll(dir.path("err.txt"));
    r.listing = readAll(dir.path("ls.txt"));
    r.kept = readAll(dir.path("kept.txt"));
    return r;
}

#define REQUIRE_TMPFS() \
    if (!canMountTmpfs()) GTEST_SKIP() << "needs root and `unshare -m` to mount a small tmpfs"

// The last line of stderr (renders print progress lines before it).
std::string lastLine(const std::string& err) {
    std::string s = err;
    while (!s.empty() && s.back() == '\n') s.pop_back();
    const size_t nl = s.rfind('\n');
    return nl == std::string::npos ? s : s.substr(nl + 1);
}

TEST(FullDisk, EveryWriterFailsAndLeavesNoFile) {
    REQUIRE_TMPFS();
    const std::string scene = test::cornellScenePath();
    struct Case {
        std::string args, output;
    } cases[] = {
        {"voxelize " + scene + " -o FULL/c.vdb --resolution 64", "c.vdb"},
        {"bake " + scene + " -o FULL/c.vdb --resolution 32 --photons 1e4", "c.vdb"},
        {"bake " + scene + " -o FULL/m.vdb --photons 1e4 --cache-backend kdtree-knn", "m.vdb"},
        {"render " + scene + " -o FULL/i.png --resolution 16 --photons 1e3 --width 64 --height 64 --spp 1",
         "i.png"},
        {"render " + scene + " -o FULL/i.exr --resolution 16 --photons 1e3 --width 64 --height 64 --spp 1",
         "i.exr"},
    };
    for (const Case& c : cases) {
        test::TempDir dir;
        const FullDiskRun r = runOnFullDisk(dir, c.args, 2048);
        EXPECT_EQ(r.code, 1) << c.args << "\n" << r.err;
        const std::string full = dir.path("full");
        EXPECT_EQ(lastLine(r.err).rfind("vdb_bake: error: " + full + "/" + c.output + ": cannot write", 0), 0u)
            << c.args << "\n" << r.err;
        EXPECT_EQ(r.listing, "") << c.args;
    }
}

TEST(FullDisk, AnExistingOutputKeepsItsBytes) {
    REQUIRE_TMPFS();
    test::TempDir dir;
    const FullDiskRun r = runOnFullDisk(
        dir, "bake " + test::cornellScenePath() + " -o FULL/kept.vdb --resolution 32 --photons 1e4", 0,
        "echo the-previous-bake > kept.vdb");
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(r.listing, "kept.vdb\n");
    EXPECT_EQ(r.kept, "the-previous-bake\n");
}

// Outputs are committed together: a --stats file that cannot be written leaves no -o either.
TEST(FullDisk, AFailedStatsWriteLeavesNoOutput) {
    REQUIRE_TMPFS();
    const std::string scene = test::cornellScenePath();
    for (const std::string sub : {"voxelize", "bake", "render"}) {
        test::TempDir dir;
        test::TempDir outDir;
        const std::string out = outDir.path(sub == "render" ? "i.png" : "c.vdb");
        std::string args = sub + " " + scene + " -o " + out + " --stats FULL/s.json --resolution 16";
        if (sub != "voxelize") args += " --photons 1e3";
        if (sub == "render") args += " --width 16 --height 16 --spp 1";
        const FullDiskRun r = runOnFullDisk(dir, args);
        EXPECT_EQ(r.code, 1) << args << "\n" << r.err;
        EXPECT_EQ(lastLine(r.err).rfind("vdb_bake: error: " + dir.path("full") + "/s.json: cannot write", 0), 0u)
            << r.err;
        EXPECT_FALSE(test::fileExists(out)) << args;
        EXPECT_TRUE(std::filesystem::is_empty(outDir.path(""))) << args;
        EXPECT_EQ(r.listing, "") << args;
    }
}

// A photon dump that does not fit leaves neither the dump nor the cache.
TEST(FullDisk, AFailedDumpLeavesNoCache) {
    REQUIRE_TMPFS();
    test::TempDir dir;
    test::TempDir outDir;
    const FullDiskRun r = runOnFullDisk(dir, "bake " + test::cornellScenePath() + " -o " +
                                                 outDir.path("c.vdb") +
                                                 " --resolution 16 --photons 1e4 --dump-photons FULL/d.vdb",
                                        1024);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(lastLine(r.err).rfind("vdb_bake: error: " + dir.path("full") + "/d.vdb: cannot write", 0), 0u)
        << r.err;
    EXPECT_TRUE(std::filesystem::is_empty(outDir.path("")));
    EXPECT_EQ(r.listing, "");
}

// A rename would replace a device node or a FIFO instead of writing to it: refused before any
// work, and the node stays what it was.
TEST(DataLoss, ANonRegularTargetIsRefusedAndKept) {
    test::TempDir dir;
    const std::string fifo = dir.path("out.vdb");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    std::vector<std::string> targets{fifo};
    if (::geteuid() == 0) {  // a character device like /dev/full (1, 7), made here, not the real one
        const std::string dev = dir.path("full.png");
        ASSERT_EQ(::mknod(dev.c_str(), S_IFCHR | 0600, makedev(1, 7)), 0);
        targets.push_back(dev);
    }
    for (const std::string& t : targets) {
        const bool image = t.size() > 4 && t.substr(t.size() - 4) == ".png";
        const std::string args = image ? "render " + test::cornellScenePath() +
                                             " -o " + t + " --resolution 16 --photons 1e3 --width 16 --height 16"
                                       : "bake " + test::cornellScenePath() + " -o " + t +
                                             " --resolution 16 --photons 1e3";
        const CmdResult r = run(args, dir);
        EXPECT_EQ(r.code, 1) << args;
        EXPECT_EQ(r.err, "vdb_bake: error: " + t +
                             ": exists and is not a regular file (a device, FIFO or socket); vdb_bake "
                             "replaces only regular files\n");
        struct stat st;
        ASSERT_EQ(::stat(t.c_str(), &st), 0);
        EXPECT_FALSE(S_ISREG(st.st_mode)) << t << " was replaced";
    }
    size_t n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path(""))) ++n;
    EXPECT_EQ(n, targets.size());  // no temporary file either
}

// The temporary name is longer than the output's: a legal 255-byte name must still work.
TEST(DataLoss, TheLongestLegalOutputNameIsWritten) {
    test::TempDir dir;
    const std::string name = std::string(255 - 4, 'n') + ".vdb";
    const CmdResult r = run("voxelize " + test::cornellScenePath() + " -o " + dir.path(name) +
                                " --resolution 16 --stats " + dir.path(std::string(250, 's') + ".json"),
                            dir);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(test::fileExists(dir.path(name)));
    size_t n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path(""))) ++n;
    EXPECT_EQ(n, 2u);
}

// ---- outputs over inputs (issue #28) ----

// Replaces every '@' in @p s with the directory @p dir.
std::string at(const test::TempDir& dir, std::string s) {
    for (size_t pos; (pos = s.find('@')) != std::string::npos;) s.replace(pos, 1, dir.path(""));
    return s;
}

// Every input file of the directory keeps its bytes: `snapshot` before, `unchanged` after.
std::vector<std::pair<std::string, std::string>> snapshot(const test::TempDir& dir) {
    std::vector<std::pair<std::string, std::string>> files;
    for (const auto& e : std::filesystem::directory_iterator(dir.path("")))
        if (e.is_regular_file()) files.push_back({e.path().string(), readAll(e.path().string())});
    return files;
}

void expectUnchanged(const std::vector<std::pair<std::string, std::string>>& before, const std::string& args) {
    for (const auto& [path, bytes] : before) EXPECT_EQ(readAll(path), bytes) << path << " changed by " << args;
}

// `merge --stats` naming a shard, the shards' scene (.json) or one of its meshes (.obj)
// replaced that file with the stats JSON (exit 0), with --partial too.
TEST(DataLoss, MergeStatsOverAnInputIsRefused) {
    test::TempDir dir;
    dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("s.json", R"({"meshes": [{"file": "tri.obj"}], "point_lights": [{"position": [0.2, 0.2, 1], "power": 10}]})");
    for (int i = 0; i < 2; ++i) {
        const CmdResult r = run(at(dir, "bake @s.json --resolution 16 --photons 2000 --shard-index " +
                                            std::to_string(i) + "/2 --shard @s" + std::to_string(i) +
                                            ".vdbshard --quiet"),
                                dir);
        ASSERT_EQ(r.code, 0) << r.err;
    }
    const auto before = snapshot(dir);
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"merge @s0.vdbshard @s1.vdbshard -o @m.vdb --stats @s1.vdbshard", "--stats: @s1.vdbshard is also an input shard"},
        {"merge @s0.vdbshard @s1.vdbshard -o @m.vdb --stats @s.json", "--stats: @s.json is also the shards' scene file"},
        {"merge @s0.vdbshard @s1.vdbshard -o @m.vdb --stats @tri.obj", "--stats: @tri.obj is also a mesh file of the scene"},
        {"merge @s0.vdbshard @s1.vdbshard -o @m.vdb --scene @s.json --stats @s.json", "--stats: @s.json is also the --scene file"},
        {"merge --partial @s0.vdbshard @s1.vdbshard -o @p.vdbshard --stats @s0.vdbshard",
         "--stats: @s0.vdbshard is also an input shard"},
        {"merge --partial @s0.vdbshard @s1.vdbshard -o @p.vdbshard --stats @s.json",
         "--stats: @s.json is also the shards' scene file"},
        {"merge --partial @s0.vdbshard @s1.vdbshard -o @p.vdbshard --stats @tri.obj",
         "--stats: @tri.obj exists and is a .obj file, not a stats file (a partial merge reads no scene"},
    };
    for (const Case& c : cases) {
        const std::string a = at(dir, c.args), m = at(dir, c.message);
        const CmdResult r = run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_EQ(r.err.rfind("vdb_bake: error: " + m, 0), 0u) << a << "\nstderr: " << r.err << "\nexpected: " << m;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        expectUnchanged(before, a);
        EXPECT_FALSE(test::fileExists(dir.path("m.vdb"))) << a;
        EXPECT_FALSE(test::fileExists(dir.path("p.vdbshard"))) << a;
    }
    // The checks have teeth: the same merges with a new stats file run.
    EXPECT_EQ(run(at(dir, "merge @s0.vdbshard @s1.vdbshard -o @m.vdb --stats @m.json --quiet"), dir).code, 0);
    EXPECT_EQ(run(at(dir, "merge --partial @s0.vdbshard @s1.vdbshard -o @p.vdbshard --stats @p.json --quiet"), dir).code, 0);
    EXPECT_TRUE(test::fileExists(dir.path("m.json")));
    EXPECT_TRUE(test::fileExists(dir.path("p.json")));
}

// A triangle glTF whose positions and texture coordinates are in the external buffer @p bin,
// lit by a point light; with @p texture, its material's base colour is that image file.
void writeGltf(const test::TempDir& dir, const std::string& name, const std::string& bin,
               const std::string& texture = "") {
    const float data[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, /* uv */ 0, 0, 1, 0, 0, 1};
    std::string bytes(sizeof data, '\0');
    std::memcpy(bytes.data(), data, sizeof data);
    dir.write(bin, bytes);
    std::string material, attributes = R"("POSITION": 0)";
    if (!texture.empty()) {
        material = R"(, "materials": [{"name": "m", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
            "textures": [{"source": 0}], "images": [{"uri": ")" + texture + R"("}])";
        attributes += R"(, "TEXCOORD_0": 1)";
    }
    dir.write(name, R"({"asset": {"version": "2.0"},
        "buffers": [{"uri": ")" + bin + R"(", "byteLength": 60}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 24}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}],
        "meshes": [{"primitives": [{"attributes": {)" + attributes + R"(})" + (texture.empty() ? "" : R"(, "material": 0)") + R"(}]}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 500}]}},
        "nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0.2, 0.2, 1]}],
        "scenes": [{"nodes": [0, 1]}], "scene": 0)" + material + "}\n");
}

// A glTF's external buffer (.bin) is a file the scene is read from: `--stats scene.bin`
// replaced the geometry, `-o data.vdb` a buffer named data.vdb. A texture image is one too.
TEST(DataLoss, GltfBuffersAndTexturesAreInputs) {
    test::TempDir dir;
    writeGltf(dir, "t.gltf", "t.bin");
    writeGltf(dir, "d.gltf", "data.vdb");
    writeGltf(dir, "x.gltf", "x.bin", "tex.png");
    {
        auto out = OIIO::ImageOutput::create(dir.path("tex.png"));
        ASSERT_TRUE(out);
        const unsigned char rgb[12] = {200, 200, 200, 200, 200, 200, 200, 200, 200, 200, 200, 200};
        ASSERT_TRUE(out->open(dir.path("tex.png"), OIIO::ImageSpec(2, 2, 3, OIIO::TypeDesc::UINT8)));
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgb));
        out->close();
    }
    dir.write("s.json", R"({"meshes": [{"file": "t.gltf"}]})");
    const auto before = snapshot(dir);
    const std::string view = " --eye 0.3,0.3,3 --target 0.3,0.3,0 --width 8 --height 8 --spp 1";
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"voxelize @t.gltf -o @v.vdb --resolution 16 --stats @t.bin", "--stats: @t.bin is also a buffer file of the scene's glTF"},
        {"bake @t.gltf -o @v.vdb --resolution 16 --photons 1000 --stats @t.bin",
         "--stats: @t.bin is also a buffer file of the scene's glTF"},
        {"bake @s.json -o @v.vdb --resolution 16 --photons 1000 --stats @t.bin",
         "--stats: @t.bin is also a buffer file of the scene's glTF"},
        {"render @t.gltf --mode path" + view + " -o @i.png --stats @t.bin",
         "--stats: @t.bin is also a buffer file of the scene's glTF"},
        {"bake @d.gltf -o @data.vdb --resolution 16 --photons 1000", "-o: @data.vdb is also a buffer file of the scene's glTF"},
        {"render @x.gltf --mode path" + view + " -o @tex.png", "-o: @tex.png is also the texture of material 'm'"},
        {"bake @x.gltf -o @v.vdb --resolution 16 --photons 1000 --stats @x.bin",
         "--stats: @x.bin is also a buffer file of the scene's glTF"},
    };
    for (const Case& c : cases) {
        const std::string a = at(dir, c.args), m = at(dir, c.message);
        const CmdResult r = run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_EQ(lastLine(r.err), "vdb_bake: error: " + m) << a;
        expectUnchanged(before, a);
        EXPECT_FALSE(test::fileExists(dir.path("v.vdb"))) << a;
        EXPECT_FALSE(test::fileExists(dir.path("i.png"))) << a;
    }
    // The scenes are valid: the same commands with other outputs run.
    EXPECT_EQ(run(at(dir, "voxelize @t.gltf -o @v.vdb --resolution 16 --stats @v.json"), dir).code, 0);
    EXPECT_EQ(run(at(dir, "render @x.gltf --mode path" + view + " -o @i.png"), dir).code, 0);
}

// Two outputs that are one file were written twice, the second rename replacing the first:
// `render -o a.png -o ./a.png`, a symlink or a hard link to the other output.
TEST(DataLoss, TwoNamesOfOneOutputAreRefused) {
    test::TempDir dir;
    dir.write("old.png", "the previous image");
    ASSERT_EQ(::symlink(dir.path("old.png").c_str(), dir.path("link.png").c_str()), 0);
    ASSERT_EQ(::link(dir.path("old.png").c_str(), dir.path("hard.png").c_str()), 0);
    ASSERT_TRUE(std::filesystem::create_directory(dir.path("sub")));
    const std::string render = "render " + test::cornellScenePath() +
                               " --mode path --width 8 --height 8 --spp 1";
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {" -o @a.png -o @a.png", "-o: @a.png is also the file given to -o"},
        {" -o @a.png -o @./a.png", "-o: @./a.png is also the file given to -o @a.png"},
        {" -o @a.png -o @sub/../a.png", "-o: @sub/../a.png is also the file given to -o @a.png"},
        {" -o @old.png -o @hard.png", "-o: @hard.png is also the file given to -o @old.png"},
        {" -o @link.png -o @old.png", "-o: @old.png is also the file given to -o @link.png"},
        {" -o @a.exr --stats @./a.exr", "--stats: @./a.exr is also the file given to -o @a.exr"},
    };
    for (const Case& c : cases) {
        const std::string a = at(dir, render + c.args), m = at(dir, c.message);
        const CmdResult r = run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_EQ(r.err, "vdb_bake: error: " + m + "\n") << a;
        EXPECT_FALSE(test::fileExists(dir.path("a.png"))) << a;
        EXPECT_FALSE(test::fileExists(dir.path("a.exr"))) << a;
        EXPECT_EQ(readAll(dir.path("old.png")), "the previous image") << a;
    }
    // Two different files still work.
    const CmdResult r = run(at(dir, render + " -o @a.png -o @sub/a.png --quiet"), dir);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(test::fileExists(dir.path("a.png")));
    EXPECT_TRUE(test::fileExists(dir.path("sub/a.png")));
}


// A cache holding NaN irradiance rendered NaN pixels with exit 0: the load refuses it by one line
// naming the file, the grid and the voxel (tests/vdbio/cache_io_test.cpp has every value).
TEST(DataLoss, RenderRefusesACacheWithNaN) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    ASSERT_EQ(run("bake " + scene + " -o " + dir.path("c.vdb") + " --resolution 16 --photons 2000 --quiet", dir).code, 0);
    const openvdb::Coord at = test::withFirstVoxelSet<openvdb::Vec3fGrid>(
        dir.path("c.vdb"), dir.path("bad.vdb"), "irradiance", openvdb::Vec3f(std::nanf(""), 0.f, 0.f));
    const CmdResult r = run("render " + scene + " --cache " + dir.path("bad.vdb") + " -o " + dir.path("i.png") +
                                " --width 8 --height 8 --spp 1",
                            dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(lastLine(r.err), "vdb_bake: error: " + dir.path("bad.vdb") + ": grid 'irradiance' holds (nan, 0, 0) at voxel (" +
                                   std::to_string(at.x()) + ", " + std::to_string(at.y()) + ", " +
                                   std::to_string(at.z()) + ") (expected finite numbers >= 0)");
    EXPECT_FALSE(test::fileExists(dir.path("i.png")));
    // The unmodified cache renders.
    EXPECT_EQ(run("render " + scene + " --cache " + dir.path("c.vdb") + " -o " + dir.path("i.png") +
                      " --width 8 --height 8 --spp 1 --quiet", dir).code, 0);
}

// A value changed after the write, valid but not what was baked (a flipped bit), is refused by the
// grid's checksum (Python's Cache.load is the same loadCache; tests/vdbio/cache_io_test.cpp has
// the checksum's cases).
TEST(DataLoss, RenderRefusesACacheWhoseValueChangedAfterTheBake) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    ASSERT_EQ(run("bake " + scene + " -o " + dir.path("c.vdb") + " --resolution 16 --photons 2000 --quiet", dir).code, 0);
    test::withFirstVoxelSet<openvdb::FloatGrid>(dir.path("c.vdb"), dir.path("bad.vdb"), "weight", 0.5f,
                                                /*keepChecksum=*/true);
    const CmdResult r = run("render " + scene + " --cache " + dir.path("bad.vdb") + " -o " + dir.path("i.png") +
                                " --width 8 --height 8 --spp 1",
                            dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(lastLine(r.err), "vdb_bake: error: " + dir.path("bad.vdb") + ": grid 'weight' does not match its "
                               "checksum (the file is corrupt: a value or its place in the grid changed after it "
                               "was written)");
    EXPECT_FALSE(test::fileExists(dir.path("i.png")));
}
}  // namespace
}  // namespace vdb_bake
