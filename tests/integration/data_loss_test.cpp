// Data loss (issue #16): a full file system, a target that is not a regular file, several
// outputs of which a later one fails, the longest legal file name. Checked by the files' state:
// no output, no temporary file, an existing file's bytes unchanged.
//
// The full disk is a small tmpfs mounted in a private mount namespace (`unshare -m`, root only:
// CI runs as root); without that the full-disk tests skip and say why.
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "cli_run.h"
#include "test_util.h"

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

}  // namespace
}  // namespace vdb_bake
