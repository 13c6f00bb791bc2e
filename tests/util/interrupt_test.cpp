// Cancelling jobs: the Interrupter object, the typed exception, and the guarantees built on it
// (no committed output, polling loops stop before doing any more work); and the CLI's signal
// handlers, which only fire an Interrupter (tools/vdb_bake/signals.h).
#include "vdb_bake/util/interrupt.h"

#include <sys/wait.h>
#include <unistd.h>

#include <signal.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "signals.h"
#include "test_util.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {
namespace {

TEST(Interrupter, NotInterruptedDoesNotThrow) {
    Interrupter i;
    EXPECT_FALSE(i.interrupted());
    EXPECT_EQ(i.signalNumber(), 0);
    EXPECT_NO_THROW(i.check());
    EXPECT_NO_THROW(checkInterrupt(nullptr));
}

TEST(Interrupter, InterruptThrowsWithTheReasonAndExitCode) {
    Interrupter i;
    i.interrupt();  // a library caller's cancel: SIGINT's status
    try {
        checkInterrupt(&i);
        FAIL() << "expected Interrupted";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.signalNumber(), SIGINT);
        EXPECT_EQ(e.exitCode(), 130);
        EXPECT_STREQ(e.what(), "interrupted by SIGINT");
    }
    i.reset();
    EXPECT_NO_THROW(i.check());
}

TEST(Interrupter, FirstReasonWins) {
    Interrupter i;
    i.interrupt(SIGTERM);
    i.interrupt(SIGINT);
    try {
        i.check();
        FAIL() << "expected Interrupted";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.exitCode(), 143);
        EXPECT_STREQ(e.what(), "interrupted by SIGTERM");
    }
}

TEST(Interrupter, CommitAfterInterruptLeavesNoFile) {
    test::TempDir dir;
    const std::string path = dir.path("out.json");
    Interrupter i;
    std::string temp;
    {
        AtomicOutput out(path, &i);
        temp = out.tempPath();
        std::ofstream(temp) << "{}\n";
        ASSERT_TRUE(test::fileExists(temp));
        i.interrupt(SIGTERM);
        EXPECT_THROW(out.commit(), Interrupted);
        EXPECT_FALSE(test::fileExists(path));
    }
    EXPECT_FALSE(test::fileExists(temp)) << "temporary file left behind";
    EXPECT_THROW(writeFileAtomic(path, "{}\n", &i), Interrupted);
    EXPECT_FALSE(test::fileExists(path));
    EXPECT_NO_THROW(writeFileAtomic(path, "{}\n"));  // another writer's output is not affected
    EXPECT_TRUE(test::fileExists(path));
}

// A group's outputs are placed together: an interrupt before the commit places none, one that
// arrives between two renames places the rest too (issue #28's sweep 19: SIGINT as the bake's
// .vdb appeared left it without its --stats JSON, exit 130, 8 runs of 8; the render's .png
// without its .exr).
TEST(Interrupter, AGroupIsPlacedWholeOrNotAtAll) {
    test::TempDir dir;
    const std::vector<std::string> paths = {dir.path("a.vdb"), dir.path("a.json"), dir.path("a.png")};
    auto write = [&](OutputGroup& g) {
        for (const std::string& p : paths) writeFileAtomic(p, "x\n", nullptr, &g);
    };
    Interrupter before;
    {
        OutputGroup g(&before);
        write(g);
        before.interrupt();
        EXPECT_THROW(g.commit(), Interrupted);
    }
    for (const std::string& p : paths) EXPECT_FALSE(test::fileExists(p)) << p;
    Interrupter during;
    std::vector<std::string> placed;
    {
        OutputGroup g(&during);
        write(g);
        g.onPlaced([&](const std::string& p) {
            placed.push_back(p);
            during.interrupt();  // the signal comes right after the first rename
        });
        EXPECT_NO_THROW(g.commit());
    }
    EXPECT_EQ(placed, paths);
    for (const std::string& p : paths) EXPECT_TRUE(test::fileExists(p)) << p;
    size_t entries = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir.path(""))) entries += e.is_regular_file();
    EXPECT_EQ(entries, paths.size()) << "a temporary file was left";
}

TEST(Interrupter, PhotonBatchLoopRunsNoBatchAfterInterrupt) {
    PhotonOptions o;
    o.photons = 100 * kBatchSize;
    Interrupter i;
    std::atomic<int> batches{0};
    forEachPhotonBatch(o, [&](size_t, uint64_t, uint64_t) { ++batches; }, &i);
    EXPECT_EQ(batches.load(), 100);
    batches = 0;
    i.interrupt();
    EXPECT_THROW(forEachPhotonBatch(o, [&](size_t, uint64_t, uint64_t) { ++batches; }, &i), Interrupted);
    EXPECT_EQ(batches.load(), 0);
}

// A job cancelled through its context stops and writes nothing: no signal involved.
TEST(Interrupter, CancelledBakeJobWritesNoFile) {
    test::TempDir dir;
    BakeJobOptions o;
    o.voxelize.grid.resolution = 16;
    o.photons.photons = 20000;
    o.voxelize.output = dir.path("b.vdb");
    o.statsPath = dir.path("b.json");
    Interrupter i;
    i.interrupt();
    JobContext c;
    c.interrupter = &i;
    EXPECT_THROW(bakeJob(test::cornellScenePath(), o, c), Interrupted);
    EXPECT_FALSE(test::fileExists(dir.path("b.vdb")));
    EXPECT_FALSE(test::fileExists(dir.path("b.json")));
    EXPECT_TRUE(std::filesystem::is_empty(dir.path("")));
}

// The CLI's handlers: SIGINT/SIGTERM fire the interrupter they were given, the first wins.
TEST(CliSignals, SignalsFireTheInterrupter) {
    // In a child: the second signal ends the process (the test below), and the handler's count
    // of signals is per process.
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        Interrupter i;
        cli::installInterruptHandlers(i);
        ::raise(SIGTERM);  // handled: the process survives
        ::_exit(i.signalNumber() == SIGTERM && i.interrupted() ? 0 : 1);
    }
    int st = 0;
    ASSERT_EQ(::waitpid(pid, &st, 0), pid);
    ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << WTERMSIG(st);
    EXPECT_EQ(WEXITSTATUS(st), 0);
}

// A second signal exits at once with 128 + signal, deleting the pending temporary files first.
TEST(CliSignals, ASecondSignalExitsAtOnceAndRemovesTemporaryFiles) {
    test::TempDir dir;
    const std::string marker = dir.path("temp_name.txt");
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        Interrupter i;
        cli::installInterruptHandlers(i);
        AtomicOutput out(dir.path("out.vdb"));
        std::ofstream(out.tempPath()) << "partial";
        std::ofstream(marker) << out.tempPath();
        ::raise(SIGINT);
        ::raise(SIGINT);  // does not return
        ::_exit(3);
    }
    int st = 0;
    ASSERT_EQ(::waitpid(pid, &st, 0), pid);
    ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << WTERMSIG(st);
    EXPECT_EQ(WEXITSTATUS(st), 130);
    std::ifstream in(marker);
    std::string temp;
    std::getline(in, temp);
    ASSERT_FALSE(temp.empty());
    EXPECT_FALSE(std::filesystem::exists(temp));
    EXPECT_FALSE(std::filesystem::exists(dir.path("out.vdb")));
}

// The watchdog exits without unwinding, so it deletes the temporary files itself.
TEST(AtomicOutputPending, RemovePendingTempFilesDeletesOnlyLiveUncommittedOnes) {
    test::TempDir dir;
    AtomicOutput committed(dir.path("done.txt"));
    std::ofstream(committed.tempPath()) << "complete";
    committed.commit();
    AtomicOutput live(dir.path("live.vdb"));
    std::ofstream(live.tempPath()) << "partial";
    ASSERT_TRUE(std::filesystem::exists(live.tempPath()));
    removePendingTempFiles();
    EXPECT_FALSE(std::filesystem::exists(live.tempPath()));
    EXPECT_TRUE(std::filesystem::exists(dir.path("done.txt")));  // a finished output stays
}

}  // namespace
}  // namespace vdb_bake
