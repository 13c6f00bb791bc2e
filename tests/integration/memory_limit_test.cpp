// --memory-limit end to end (issues #16, #28): the CLI's measured peak memory (wait4's ru_maxrss
// of the child process, the whole process from exec to exit) is at most the
// `memory_estimate_bytes` its --stats report (the promise a limit makes, whatever the load and
// the thread timing: run these with the machine busy) and not more than kLooseness below it; a
// run under a limit 3 % above that estimate is accepted and stays under the limit, and a limit
// 5 % below it is refused before anything is written (exit 1, the documented one-line message,
// no output or temporary file).
//
// The CLI runs under a probe (this file built with VDB_BAKE_RSS_PROBE, a separate executable of
// a few MiB) that forks it and reports its wait4 rusage: Linux carries the high-water RSS of the
// address space a process leaves across exec(), so a child spawned straight from this test
// process (hundreds of MiB after the other tests) would report at least that.
//
// Under AddressSanitizer or ThreadSanitizer the process's RSS is mostly shadow memory and
// quarantine, which says nothing about the estimate: the tests skip themselves there.
#ifdef VDB_BAKE_RSS_PROBE

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>

// vdb_bake_rss_probe RESULT CMD [ARGS...]: runs CMD and writes "EXIT_CODE MAXRSS_KIB" to RESULT.
int main(int argc, char** argv) {
    if (argc < 3) return 2;
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::execv(argv[2], argv + 2);
        ::_exit(127);
    }
    int status = 0;
    struct rusage usage {};
    if (pid < 0 || ::wait4(pid, &status, 0, &usage) != pid) return 2;
    std::FILE* f = std::fopen(argv[1], "w");
    if (!f) return 2;
    std::fprintf(f, "%d %ld\n", WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                 long(usage.ru_maxrss));
    return std::fclose(f) == 0 ? 0 : 2;
}

#else

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../../bench/procedural.h"
#include "test_util.h"

extern char** environ;

namespace vdb_bake {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

#define SKIP_IF_SANITIZED()                                                                      \
    if (kSanitized)                                                                              \
    GTEST_SKIP() << "peak RSS under a sanitizer (shadow memory, quarantine) says nothing about " \
                    "the memory estimate"

struct Run {
    int code = -1;
    uint64_t peakBytes = 0;  ///< the child's peak RSS (wait4 ru_maxrss)
    std::string err;
};

std::string readAll(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Runs `vdb_bake ARGS` under the probe (see the file comment), stdout and stderr into @p logs.
Run runCli(const std::vector<std::string>& args, const test::TempDir& logs) {
    const std::string probe =
        (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "vdb_bake_rss_probe")
            .string();
    const std::string result = logs.path("rusage.txt");
    std::vector<std::string> argv{probe, result, test::vdbBakeExe()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (std::string& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    const std::string out = logs.path("stdout.txt"), err = logs.path("stderr.txt");
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    Run r;
    std::filesystem::remove(result);
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, cargv[0], &files, nullptr, cargv.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    int status = 0;
    if (spawned != 0 || ::waitpid(pid, &status, 0) != pid || !WIFEXITED(status) ||
        WEXITSTATUS(status) != 0) {
        r.err = "the probe " + probe + " failed";
        return r;
    }
    std::ifstream in(result);
    long maxRssKib = 0;
    in >> r.code >> maxRssKib;
    r.peakBytes = uint64_t(maxRssKib) * 1024u;  // Linux: KiB
    r.err = readAll(err);
    return r;
}

std::vector<std::string> withDir(std::vector<std::string> args, const test::TempDir& dir) {
    for (std::string& a : args)
        for (size_t pos; (pos = a.find('@')) != std::string::npos;) a.replace(pos, 1, dir.path(""));
    return args;
}

// How far above the peak the estimate may be (docs/RELIABILITY.md, "Memory budget"): it takes
// the worst split of the work between the threads' arenas, the RSS at exit at the peak before
// it, and counts the kd-tree merge's batch buffers all kept and the image at 27 bytes per pixel.
// First set at 25 %; the dense scene's voxelize measured 31-33 % (its ~200 chunks of touches
// counted all in the workers' arenas, where they stay), so 40 %. That was a ratio to a peak
// holding ~90 MiB of OpenImageIO and its libraries, which every CLI process loaded at start;
// since they are loaded only for images (util/image_codec.h) the same over-estimate in bytes is
// a larger part of a smaller peak: the dense voxelize +84.3 MiB over a 255.0 MiB peak before,
// +83.6 MiB over 167.1 MiB after (1.50x), measured back to back on one machine. So 60 %.
constexpr double kLooseness = 1.60;

// The three runs of one command (see the file comment). @p outputs are the files it writes
// (with @ for its directory).
void checkUnderLimit(const std::vector<std::string>& command,
                     const std::vector<std::string>& outputs) {
    test::TempDir logs;
    const double mib = 1048576.0;

    // (b) The measured peak against the estimate the run reports.
    uint64_t estimate = 0;
    {
        test::TempDir dir;
        std::vector<std::string> args = withDir(command, dir);
        args.insert(args.end(), {"--stats", dir.path("s.json"), "--quiet"});
        const Run r = runCli(args, logs);
        ASSERT_EQ(r.code, 0) << r.err;
        const auto stats = nlohmann::json::parse(readAll(dir.path("s.json")));
        estimate = stats["memory_estimate_bytes"].get<uint64_t>();
        ASSERT_GT(estimate, 0u);
        // The figures docs/RELIABILITY.md quotes, in the test's output and its XML report.
        std::printf("[ memory   ] peak %.1f MiB, estimate %.1f MiB, peak/estimate %.3f\n",
                    double(r.peakBytes) / mib, double(estimate) / mib,
                    double(r.peakBytes) / double(estimate));
        ::testing::Test::RecordProperty("peak_bytes", std::to_string(r.peakBytes));
        ::testing::Test::RecordProperty("estimate_bytes", std::to_string(estimate));
        EXPECT_LE(r.peakBytes, estimate) << "measured peak " << double(r.peakBytes) / mib
                                         << " MiB, estimate " << double(estimate) / mib << " MiB";
        EXPECT_LE(double(estimate), kLooseness * double(r.peakBytes))
            << "measured peak " << double(r.peakBytes) / mib << " MiB, estimate "
            << double(estimate) / mib << " MiB";
    }

    // (a) A limit 3 % above the estimate: accepted, and the peak stays under it. Not 1 %: the
    // estimate is the RSS at the check plus the work to come, and that RSS (after the scene load
    // and the BVH build, whose freed memory malloc keeps) differs between runs of one command.
    // The dense bake's estimate was 390.3-392.2 MiB in four runs and 400 MiB in a fifth at load
    // ~8 (session 15), so a limit 1 % above one run's estimate was refused by another: a
    // refusal, which keeps the promise, but not what this part claims.
    {
        test::TempDir dir;
        const uint64_t limit = estimate + 3 * estimate / 100;
        std::vector<std::string> args = withDir(command, dir);
        args.insert(args.end(), {"--memory-limit", std::to_string(limit), "--quiet"});
        const Run r = runCli(args, logs);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_LT(r.peakBytes, limit) << "measured peak " << double(r.peakBytes) / mib
                                      << " MiB, limit " << double(limit) / mib << " MiB";
        for (const std::string& o : withDir(outputs, dir)) EXPECT_TRUE(test::fileExists(o)) << o;
    }

    // (c) A limit 5 % below it: refused before anything is written.
    {
        test::TempDir dir;
        const uint64_t limit = estimate - estimate / 20;
        std::vector<std::string> args = withDir(command, dir);
        args.insert(args.end(), {"--memory-limit", std::to_string(limit)});
        const Run r = runCli(args, logs);
        EXPECT_EQ(r.code, 1) << r.err;
        EXPECT_EQ(r.err.rfind("vdb_bake: error: --memory-limit: estimated peak memory ", 0), 0u)
            << r.err;
        EXPECT_NE(r.err.find(" exceeds the limit of "), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("; nothing was done\n"), std::string::npos) << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        for (const std::string& o : withDir(outputs, dir)) EXPECT_FALSE(test::fileExists(o)) << o;
        for (const auto& e : std::filesystem::directory_iterator(dir.path("")))
            ADD_FAILURE() << "left behind: " << e.path();
    }
}

TEST(MemoryLimit, VoxelizeStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit({"voxelize", test::cornellScenePath(), "-o", "@c.vdb", "--resolution", "128"},
                    {"@c.vdb"});
}

// The dump is counted at its limit (memory_estimate.cpp): a limit below the bake's ~1.9e5 hits,
// so that the dump fills it (with a limit above the hits the estimate is high by the difference).
TEST(MemoryLimit, OctreeBakeWithMipLevelsAndDumpStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit(
        {"bake", test::cornellScenePath(), "-o", "@c.vdb", "--resolution", "96", "--photons", "1e5",
         "--mip-levels", "3", "--dump-photons", "@p.vdb", "--dump-limit", "5e4"},
        {"@c.vdb", "@p.vdb"});
}

// --target-error keeps the rounds' sums (one accumulator, 64 bytes per cluster) beside each
// round's: at resolution 256 that is ~27 MiB of the peak. A target no round reaches: all four
// rounds up to the cap. Per-thread accumulators: since the write streams its grids (issue #21)
// the photon pass is the peak, and under --accumulator auto a limit 5 % below the estimate
// would be met by the shared accumulator (the test after next) instead of refused.
TEST(MemoryLimit, OctreeBakeWithTargetErrorStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit({"bake", test::cornellScenePath(), "-o", "@c.vdb", "--resolution", "256",
                     "--photons", "3e5", "--target-error", "1e-4", "--accumulator", "per-thread"},
                    {"@c.vdb"});
}

// One shared accumulator instead of a copy per splat thread and a merged one (photon_tracer.h,
// AccumulatorMode): at resolution 256, 2 threads, ~54 MiB less.
TEST(MemoryLimit, OctreeBakeWithSharedAccumulatorStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit({"bake", test::cornellScenePath(), "-o", "@c.vdb", "--resolution", "256",
                     "--photons", "3e5", "--accumulator", "shared"},
                    {"@c.vdb"});
}

// --accumulator auto under a --memory-limit that the per-thread copies exceed and the shared
// accumulator meets: the bake runs with the shared one and its estimate (how close the peak
// comes to it: the test above), and the same limit refuses --accumulator per-thread.
TEST(MemoryLimit, AutomaticAccumulatorIsSharedWhenOnlyThatFitsTheLimit) {
    SKIP_IF_SANITIZED();
    test::TempDir logs;
    auto estimateOf = [&](const char* mode) {
        test::TempDir dir;
        const auto r = runCli(
            {"bake", test::cornellScenePath(), "-o", dir.path("c.vdb"), "--resolution", "256",
             "--photons", "3e5", "--accumulator", mode, "--stats", dir.path("s.json"), "--quiet"},
            logs);
        EXPECT_EQ(r.code, 0) << r.err;
        const auto stats = nlohmann::json::parse(readAll(dir.path("s.json")));
        EXPECT_EQ(stats["accumulator"].get<std::string>(), mode);
        return stats["memory_estimate_bytes"].get<uint64_t>();
    };
    const uint64_t perThread = estimateOf("per-thread"), shared = estimateOf("shared");
    if (perThread <= shared)
        GTEST_SKIP() << "one splat thread here: both modes hold one accumulator";
    // The copies (27 MiB each) raise the bake's peak by at least most of one.
    ASSERT_GT(perThread - shared, 20u << 20);
    const uint64_t limit = shared + (perThread - shared) / 2;
    test::TempDir dir;
    const auto r = runCli({"bake", test::cornellScenePath(), "-o", dir.path("c.vdb"),
                           "--resolution", "256", "--photons", "3e5", "--memory-limit",
                           std::to_string(limit), "--stats", dir.path("s.json"), "--quiet"},
                          logs);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto stats = nlohmann::json::parse(readAll(dir.path("s.json")));
    EXPECT_EQ(stats["accumulator"].get<std::string>(), "shared");
    EXPECT_LT(stats["memory_estimate_bytes"].get<uint64_t>(), limit);
    const auto refused = runCli({"bake", test::cornellScenePath(), "-o", dir.path("d.vdb"),
                                 "--resolution", "256", "--photons", "3e5", "--memory-limit",
                                 std::to_string(limit), "--accumulator", "per-thread"},
                                logs);
    EXPECT_EQ(refused.code, 1) << refused.err;
    EXPECT_NE(refused.err.find(" exceeds the limit of "), std::string::npos) << refused.err;
    EXPECT_FALSE(test::fileExists(dir.path("d.vdb")));
}

TEST(MemoryLimit, KdTreeBakeStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit({"bake", test::cornellScenePath(), "-o", "@k.vdb", "--cache-backend",
                     "kdtree-knn", "--photons", "3e5"},
                    {"@k.vdb"});
}

TEST(MemoryLimit, RenderWithInMemoryBakeStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    checkUnderLimit(
        {"render", test::cornellScenePath(), "-o", "@r.png", "--resolution", "64", "--photons",
         "5e4", "--width", "96", "--height", "96", "--spp", "1", "--gather-rays", "8"},
        {"@r.png"});
}

// A larger scene than the Cornell box: bench/procedural.h's displaced spheres, 2e5 triangles (the
// issue's 1M-triangle PLY took 1 % limits over; this size runs in seconds), written as OBJ + MTL.
// Voxelize and bake it under a limit 3 % above their estimates (per-thread accumulators: under
// --accumulator auto a limit 5 % below the estimate is met by the shared one instead of refused).
// Not rendered: an OBJ has no camera.
void writeSpheres(const std::string& obj, const std::string& mtl) {
    const Scene s = bench::displacedSpheres(200000);
    std::ofstream m(mtl);
    for (const auto& mat : s.materials)
        m << "newmtl " << mat.name << "\nKd " << mat.albedo.x << ' ' << mat.albedo.y << ' '
          << mat.albedo.z << "\nKe " << mat.emission.x << ' ' << mat.emission.y << ' '
          << mat.emission.z << "\n\n";
    std::ofstream o(obj);
    o << "mtllib " << std::filesystem::path(mtl).filename().string() << "\n";
    o.precision(9);
    for (const auto& p : s.positions) o << "v " << p.x << ' ' << p.y << ' ' << p.z << "\n";
    uint32_t current = ~0u;
    for (size_t i = 0; i < s.triangles.size(); ++i) {
        if (s.triangleMaterial[i] != current) {
            current = s.triangleMaterial[i];
            o << "usemtl " << s.materials[current].name << "\n";
        }
        o << "f " << s.triangles[i][0] + 1 << ' ' << s.triangles[i][1] + 1 << ' '
          << s.triangles[i][2] + 1 << "\n";
    }
    ASSERT_TRUE(o.good() && m.good());
}

TEST(MemoryLimit, DenseSceneStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    test::TempDir scene;
    const std::string obj = scene.path("spheres.obj");
    writeSpheres(obj, scene.path("spheres.mtl"));
    checkUnderLimit({"voxelize", obj, "-o", "@c.vdb", "--resolution", "192"}, {"@c.vdb"});
    checkUnderLimit({"bake", obj, "-o", "@c.vdb", "--resolution", "192", "--photons", "2e4",
                     "--accumulator", "per-thread"},
                    {"@c.vdb"});
}

// bake --voxels reads the unlit cache instead of voxelizing: its estimate replays that load
// (from the file's grid statistics) in place of the voxelization, whose peak is now below the
// load's (the load copies the clusters into the tree's order). At resolution 256 with the
// cluster albedo read for the display grids; merge --voxels takes the same replay.
TEST(MemoryLimit, BakeWithVoxelsStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    test::TempDir voxels;
    const std::string v = voxels.path("v.vdb");
    const auto made = runCli(
        {"voxelize", test::cornellScenePath(), "-o", v, "--resolution", "256", "--quiet"}, voxels);
    ASSERT_EQ(made.code, 0) << made.err;
    checkUnderLimit({"bake", test::cornellScenePath(), "--voxels", v, "-o", "@c.vdb", "--photons",
                     "1e5", "--accumulator", "per-thread"},
                    {"@c.vdb"});
}

// merge adds the shards into one accumulator beside the voxelized cache, then writes it: the
// estimate (the voxelize job's plus the sums and a chunk) must hold over the read+add phase,
// where the merge also held a second, zeroed accumulator for the fixed-point steps until
// session 27 (Cornell at 1024: 1562 MiB against an estimate of 1353 MiB; this test, at 512:
// 437.6 MiB against 392.1 MiB).
TEST(MemoryLimit, MergeStaysUnderItsEstimate) {
    SKIP_IF_SANITIZED();
    test::TempDir shards;
    for (const char* i : {"0/2", "1/2"}) {
        const auto made = runCli({"bake", test::cornellScenePath(), "--resolution", "512",
                                  "--photons", "4e4", "--shard-index", i, "--shard",
                                  shards.path(std::string("s") + i[0] + ".vdbshard"), "--quiet"},
                                 shards);
        ASSERT_EQ(made.code, 0) << made.err;
    }
    checkUnderLimit(
        {"merge", shards.path("s0.vdbshard"), shards.path("s1.vdbshard"), "-o", "@m.vdb"},
        {"@m.vdb"});
}

}  // namespace
}  // namespace vdb_bake

#endif  // VDB_BAKE_RSS_PROBE
