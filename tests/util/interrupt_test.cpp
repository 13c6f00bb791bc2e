// SIGINT/SIGTERM handling: the flag, the typed exception, and the guarantees built on it
// (no committed output, polling loops stop before doing any more work).
#include "vdb_bake/util/interrupt.h"

#include <signal.h>

#include <atomic>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "test_util.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/util/atomic_file.h"

namespace vdb_bake {
namespace {

class InterruptTest : public ::testing::Test {
protected:
    void SetUp() override { resetInterruptForTesting(); }
    void TearDown() override {
        resetInterruptForTesting();
        ::signal(SIGINT, SIG_DFL);
        ::signal(SIGTERM, SIG_DFL);
    }
};

TEST_F(InterruptTest, NoSignalNoThrow) {
    EXPECT_EQ(interruptSignal(), 0);
    EXPECT_NO_THROW(throwIfInterrupted());
}

TEST_F(InterruptTest, SigintThrowsWithSignalNumberAndExitCode130) {
    ASSERT_EQ(::raise(SIGINT), 0);  // handled: the test process survives
    EXPECT_EQ(interruptSignal(), SIGINT);
    try {
        throwIfInterrupted();
        FAIL() << "expected Interrupted";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.signalNumber(), SIGINT);
        EXPECT_EQ(e.exitCode(), 130);
        EXPECT_STREQ(e.what(), "interrupted by SIGINT");
    }
}

TEST_F(InterruptTest, SigtermExitCode143AndFirstSignalWins) {
    ASSERT_EQ(::raise(SIGTERM), 0);
    installInterruptHandlers();  // SA_RESETHAND removed the SIGTERM handler; keep the process alive
    ASSERT_EQ(::raise(SIGINT), 0);
    try {
        throwIfInterrupted();
        FAIL() << "expected Interrupted";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.exitCode(), 143);
        EXPECT_STREQ(e.what(), "interrupted by SIGTERM");
    }
}

TEST_F(InterruptTest, CommitAfterSignalLeavesNoFile) {
    test::TempDir dir;
    const std::string path = dir.path("out.json");
    std::string temp;
    {
        AtomicOutput out(path);
        temp = out.tempPath();
        std::ofstream(temp) << "{}\n";
        ASSERT_TRUE(test::fileExists(temp));
        ASSERT_EQ(::raise(SIGTERM), 0);
        EXPECT_THROW(out.commit(), Interrupted);
        EXPECT_FALSE(test::fileExists(path));
    }
    EXPECT_FALSE(test::fileExists(temp)) << "temporary file left behind";
    EXPECT_THROW(writeFileAtomic(path, "{}\n"), Interrupted);
    EXPECT_FALSE(test::fileExists(path));
}

TEST_F(InterruptTest, PhotonBatchLoopRunsNoBatchAfterSignal) {
    PhotonOptions o;
    o.photons = 100 * kBatchSize;
    std::atomic<int> batches{0};
    forEachPhotonBatch(o, [&](size_t, uint64_t, uint64_t) { ++batches; });
    EXPECT_EQ(batches.load(), 100);
    batches = 0;
    ASSERT_EQ(::raise(SIGINT), 0);
    EXPECT_THROW(forEachPhotonBatch(o, [&](size_t, uint64_t, uint64_t) { ++batches; }), Interrupted);
    EXPECT_EQ(batches.load(), 0);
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
