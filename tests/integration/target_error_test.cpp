// `bake --target-error` and `render --target-error` through the executable: one line per round,
// the rounds in --stats, a stopped bake equal to `bake --photons N --radius R`, the cap reported
// on stderr as not converged, and bad values and combinations refused by one line naming the
// flag.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_bake/pipeline/load_bake_job.h"
#include "vdb_bake/pipeline/scene_job.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;

nlohmann::json readJson(const std::string& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
}

size_t count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
    return n;
}

// A large target converges after the second round; the stats list both rounds, and the cache
// equals the plain bake of the photons it traced with the radius it reports.
TEST(CliTargetError, ConvergedBakeListsRoundsAndEqualsThePlainBake) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    CmdResult b = run("bake " + scene + " -o " + dir.path("t.vdb") + " --resolution 32 --photons 1e6" +
                          " --target-error 1 --seed 4 --stats " + dir.path("t.json"),
                      dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_EQ(count(b.out, "  round "), 2u) << b.out;
    EXPECT_NE(b.out.find("round 1: 65536 photons"), std::string::npos) << b.out;
    EXPECT_NE(b.out.find("round 2: 131072 photons, error estimate "), std::string::npos) << b.out;
    EXPECT_NE(b.out.find("converged after 131072 photons"), std::string::npos) << b.out;
    EXPECT_EQ(test::withoutProgressLines(b.err), "") << b.err;
    const auto st = readJson(dir.path("t.json"));
    const auto& te = st["target_error"];
    EXPECT_EQ(te["target"].get<double>(), 1.0);
    EXPECT_TRUE(te["converged"].get<bool>());
    EXPECT_EQ(te["photons"].get<uint64_t>(), 131072u);
    ASSERT_EQ(te["rounds"].size(), 2u);
    EXPECT_TRUE(te["rounds"][0]["error_estimate"].is_null());
    EXPECT_EQ(te["rounds"][1]["photons"].get<uint64_t>(), 131072u);
    const double e = te["rounds"][1]["error_estimate"].get<double>();
    EXPECT_GT(e, 0.0);
    EXPECT_LE(e, 1.0);
    EXPECT_GE(te["rounds"][1]["seconds"].get<double>(), 0.0);
    EXPECT_EQ(st["photons_emitted"].get<uint64_t>(), 131072u);

    // The same photons as a plain bake with the radius the rounds used (printed with %.17g).
    char radius[64];
    std::snprintf(radius, sizeof radius, "%.17g", st["radius"].get<double>());
    CmdResult p = run("bake " + scene + " -o " + dir.path("p.vdb") + " --resolution 32 --photons 131072" +
                          " --seed 4 --radius " + radius + " --quiet",
                      dir);
    ASSERT_EQ(p.code, 0) << p.err;
    const Scene s = loadSceneJob(scene);
    const BakeJobResult t = loadBakeJob(dir.path("t.vdb"), s);
    const BakeJobResult q = loadBakeJob(dir.path("p.vdb"), s);
    ASSERT_TRUE(t.cache && q.cache);
    EXPECT_TRUE(t.cache->clusters() == q.cache->clusters());
    EXPECT_EQ(t.cache->info.photons, 131072u);
}

// The cap stops the bake before the target: a warning on stderr, converged false in the stats.
TEST(CliTargetError, CapReachedIsReportedAsNotConverged) {
    test::TempDir dir;
    CmdResult b = run("bake " + test::cornellScenePath() + " -o " + dir.path("t.vdb") +
                          " --resolution 24 --photons 100000 --target-error 0.001 --stats " + dir.path("t.json"),
                      dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.err.find("vdb_bake: warning: not converged: the --photons cap of 100000 photons was "
                         "reached with error estimate "),
              std::string::npos)
        << b.err;
    EXPECT_NE(b.err.find("above --target-error 0.001"), std::string::npos) << b.err;
    const auto te = readJson(dir.path("t.json"))["target_error"];
    EXPECT_FALSE(te["converged"].get<bool>());
    EXPECT_EQ(te["photons"].get<uint64_t>(), 100000u);
    EXPECT_EQ(te["rounds"].size(), 2u);
}

// A cap within the first round: one round, no estimate, said so.
TEST(CliTargetError, CapOfOneRoundHasNoEstimate) {
    test::TempDir dir;
    CmdResult b = run("bake " + test::cornellScenePath() + " -o " + dir.path("t.vdb") +
                          " --resolution 16 --photons 5000 --target-error 0.5",
                      dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_EQ(b.err, "vdb_bake: warning: not converged: the --photons cap of 5000 photons allows "
                     "one round, so no error estimate (a second round needs 131072 photons)\n");
}

// render without --cache bakes in memory with the same rounds.
TEST(CliTargetError, RenderInMemoryBakeRunsTheRounds) {
    test::TempDir dir;
    CmdResult r = run("render " + test::cornellScenePath() + " -o " + dir.path("r.png") +
                          " --resolution 24 --photons 2e5 --target-error 1 --width 16 --height 16 --spp 1"
                          " --gather-rays 4",
                      dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("converged after 131072 photons"), std::string::npos) << r.out;
}

void expectRefused(const std::string& args, const std::string& message) {
    test::TempDir dir;
    CmdResult r = run(args, dir);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    EXPECT_EQ(r.err, "vdb_bake: error: " + message + "\n") << args;
}

TEST(CliTargetError, BadValuesAndCombinationsAreRefusedByName) {
    const std::string bake = "bake " + test::cornellScenePath() + " -o /tmp/never_written.vdb ";
    const std::string range = "--target-error: must be a relative error in (0, 1], e.g. 0.05";
    expectRefused(bake + "--target-error 0", range);
    expectRefused(bake + "--target-error 1.5", range);
    expectRefused(bake + "--target-error -0.1", range);
    expectRefused(bake + "--target-error nan", range);
    expectRefused(bake + "--cache-backend kdtree-knn --target-error 0.1",
                  "--target-error: applies to the octree backend only (a kdtree-knn estimate's "
                  "noise is set by --knn, not by the photon count)");
    expectRefused(bake + "--target-error 0.1 --dump-photons /tmp/never_written_dump.vdb",
                  "--dump-photons: not with --target-error (the dump's sample and powers are set "
                  "by a photon count known up front)");
    expectRefused("render " + test::cornellScenePath() + " -o /tmp/never_written.png --mode path "
                  "--target-error 0.1",
                  "--target-error: path mode bakes nothing");
}

}  // namespace
}  // namespace vdb_bake
