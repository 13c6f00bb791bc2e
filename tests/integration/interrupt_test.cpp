// SIGINT/SIGTERM sent to a running vdb_bake: it must stop within the deadline, exit 128 + signal
// and leave nothing (neither the output nor a temporary file) in the output directory.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

extern char** environ;

namespace vdb_bake {
namespace {

using Clock = std::chrono::steady_clock;

// Stages that do not poll (scene load, BVH build) are short for the Cornell box; the bound is
// generous because a loaded CI machine runs tests in parallel.
constexpr auto kStartTimeout = std::chrono::seconds(120);
// The issue asks for a stop within a second; allow two for process exit and a loaded machine.
constexpr auto kStopDeadline = std::chrono::seconds(2);

class Child {
public:
    /// Starts test::vdbBakeExe() with @p args; stdout is a pipe read by waitForLine, stderr goes to
    /// @p errFile.
    Child(const std::vector<std::string>& args, const std::string& errFile) {
        int fds[2];
        if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_adddup2(&fa, fds[1], STDOUT_FILENO);
        posix_spawn_file_actions_addclose(&fa, fds[0]);
        posix_spawn_file_actions_addclose(&fa, fds[1]);
        posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, errFile.c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0644);
        std::vector<std::string> argv{test::vdbBakeExe()};
        argv.insert(argv.end(), args.begin(), args.end());
        std::vector<char*> cargv;
        for (auto& a : argv) cargv.push_back(a.data());
        cargv.push_back(nullptr);
        const int rc = ::posix_spawn(&mPid, test::vdbBakeExe().c_str(), &fa, nullptr, cargv.data(), environ);
        posix_spawn_file_actions_destroy(&fa);
        ::close(fds[1]);
        mOut = fds[0];
        if (rc != 0) throw std::runtime_error("posix_spawn failed");
    }
    ~Child() {
        if (mPid > 0) {  // the test failed before the child exited: do not leave it running
            ::kill(mPid, SIGKILL);
            int st;
            ::waitpid(mPid, &st, 0);
        }
        ::close(mOut);
    }

    /// Reads stdout until a line starting with @p prefix arrives; false on EOF or timeout.
    bool waitForLine(const std::string& prefix, Clock::duration timeout) {
        const auto end = Clock::now() + timeout;
        while (Clock::now() < end) {
            for (size_t nl; (nl = mBuf.find('\n')) != std::string::npos;) {
                const std::string line = mBuf.substr(0, nl);
                mBuf.erase(0, nl + 1);
                if (line.rfind(prefix, 0) == 0) return true;
            }
            pollfd p{mOut, POLLIN, 0};
            const int ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count());
            if (::poll(&p, 1, std::max(ms, 1)) <= 0) continue;
            char buf[4096];
            const ssize_t n = ::read(mOut, buf, sizeof buf);
            if (n <= 0) return false;
            mBuf.append(buf, size_t(n));
        }
        return false;
    }

    void signal(int sig) { ASSERT_EQ(::kill(mPid, sig), 0); }
    pid_t pid() const { return mPid; }

    /// Waits for exit; returns the wait status, or -1 when the child is still running at the
    /// deadline.
    int waitUntil(Clock::time_point deadline) {
        while (true) {
            int st = 0;
            const pid_t r = ::waitpid(mPid, &st, WNOHANG);
            if (r == mPid) {
                mPid = -1;
                return st;
            }
            if (Clock::now() >= deadline) return -1;
            std::this_thread::sleep_for(std::chrono::milliseconds(5));  // polling, not a delay
        }
    }

private:
    pid_t mPid = -1;
    int mOut = -1;
    std::string mBuf;
};

std::string readFile(const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// Runs @p args, waits for the stdout line starting with @p startedLine (printed just before the
// long stage), sends @p sig and checks the exit, the message and the empty output directory.
void expectCleanInterrupt(const std::vector<std::string>& args, const std::string& startedLine,
                          int sig, const std::string& signame, const test::TempDir& outDir) {
    test::TempDir logDir;
    const std::string errFile = logDir.path("stderr.txt");
    Child child(args, errFile);
    ASSERT_TRUE(child.waitForLine(startedLine, kStartTimeout))
        << "no '" << startedLine << "' line; stderr: " << readFile(errFile);
    child.signal(sig);
    const auto sent = Clock::now();
    const int st = child.waitUntil(sent + kStopDeadline);
    ASSERT_NE(st, -1) << "still running " << kStopDeadline.count() << " s after " << signame;
    ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    EXPECT_EQ(WEXITSTATUS(st), 128 + sig);
    const std::string err = readFile(errFile);
    EXPECT_NE(err.find("vdb_bake: interrupted by " + signame + "\n"), std::string::npos) << err;
    std::vector<std::string> left;
    for (const auto& e : std::filesystem::directory_iterator(outDir.path("")))
        left.push_back(e.path().filename().string());
    EXPECT_TRUE(left.empty()) << "left in the output directory: " << left.front();
}

TEST(CliInterrupt, SigintDuringBakeExits130AndLeavesNoFile) {
    test::TempDir dir;
    // 1e9 photons take minutes: the run can only end this fast by being interrupted.
    expectCleanInterrupt({"bake", test::cornellScenePath(), "-o", dir.path("out.vdb"), "--resolution",
                          "48", "--photons", "1e9", "--stats", dir.path("s.json")},
                         "baking ", SIGINT, "SIGINT", dir);
}

TEST(CliInterrupt, SigtermDuringRenderExits143AndLeavesNoFile) {
    test::TempDir dir;
    expectCleanInterrupt({"render", test::cornellScenePath(), "--mode", "path", "-o", dir.path("out.exr"),
                          "-o", dir.path("out.png"), "--width", "2048", "--height", "2048", "--spp",
                          "256", "--stats", dir.path("s.json")},
                         "rendering ", SIGTERM, "SIGTERM", dir);
}

TEST(CliInterrupt, SigtermDuringInMemoryBakeOfRender) {
    test::TempDir dir;
    expectCleanInterrupt({"render", test::cornellScenePath(), "-o", dir.path("out.exr"), "--resolution",
                          "48", "--photons", "1e9"},
                         "baking ", SIGTERM, "SIGTERM", dir);
}

// A stage that cannot poll: the scene is a FIFO whose writer stays silent, so the JSON reader
// blocks in read(2) (as on a stalled network file system). The watchdog must still end the run
// within the deadline, with the usual message and exit status and no file left.
TEST(CliInterrupt, SigtermWhileBlockedInANonPollingStage) {
    test::TempDir dir;
    test::TempDir in;
    const std::string fifo = in.path("scene.json");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    test::TempDir logDir;
    const std::string errFile = logDir.path("stderr.txt");
    Child child({"bake", fifo, "-o", dir.path("out.vdb"), "--resolution", "32"}, errFile);
    // Opening the write end succeeds only once the child has the FIFO open for reading.
    int writer = -1;
    const auto end = Clock::now() + kStartTimeout;
    while (writer < 0 && Clock::now() < end) {
        writer = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
        if (writer < 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_GE(writer, 0) << "the child never opened the scene; stderr: " << readFile(errFile);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // let it block in read(2)
    child.signal(SIGTERM);
    const int st = child.waitUntil(Clock::now() + kStopDeadline);
    ::close(writer);
    ASSERT_NE(st, -1) << "still running " << kStopDeadline.count() << " s after SIGTERM";
    ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    EXPECT_EQ(WEXITSTATUS(st), 143);
    EXPECT_EQ(readFile(errFile), "vdb_bake: interrupted by SIGTERM\n");
    EXPECT_TRUE(std::filesystem::is_empty(dir.path("")));
}

// True when /proc/PID/status lists @p sig among the caught signals (a handler is installed).
bool catches(pid_t pid, int sig) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("SigCgt:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> (sig - 1)) & 1;
    return false;
}

std::vector<std::string> entries(const test::TempDir& dir) {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir.path("")))
        names.push_back(e.path().filename().string());
    return names;
}

// A second Ctrl-C while the cache is being written (a stage that does not poll: the first signal
// waits for the watchdog) stops the run at once, and still takes the temporary file along.
TEST(CliInterrupt, SecondSignalDuringTheWriteLeavesNoTemporaryFile) {
    test::TempDir dir;
    test::TempDir logDir;
    const std::string errFile = logDir.path("stderr.txt");
    // Resolution 300: a write of ~1 s on this machine (2.4-3.6 s at 400). Few photons and a small
    // radius (3 world units, ~2 voxels) so the bake before it is short: the automatic radius for
    // 1e4 photons at 400 is 39 voxels, whose 84 M cluster updates took 21 s natively and, under
    // TSan on a loaded machine, pushed the write past kStartTimeout (116 s, then 120 s: the test
    // failed; with --radius 3 voxelizing at 400 alone then took 78 s under TSan with load 7).
    Child child({"bake", test::cornellScenePath(), "-o", dir.path("out.vdb"), "--resolution", "300",
                 "--photons", "1e4", "--radius", "3"},
                errFile);
    const auto end = Clock::now() + kStartTimeout;
    while (entries(dir).empty() && Clock::now() < end)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const std::vector<std::string> seen = entries(dir);
    ASSERT_EQ(seen.size(), 1u) << "no temporary file appeared; stderr: " << readFile(errFile);
    EXPECT_EQ(seen.front().rfind(".out.tmp", 0), 0u) << seen.front();
    child.signal(SIGINT);
    // Apart, so the two are not merged into one pending signal.
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    child.signal(SIGINT);
    const int st = child.waitUntil(Clock::now() + kStopDeadline);
    ASSERT_NE(st, -1) << "still running after the second SIGINT";
    ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    EXPECT_EQ(WEXITSTATUS(st), 130);
    EXPECT_NE(readFile(errFile).find("vdb_bake: interrupted by SIGINT\n"), std::string::npos)
        << readFile(errFile);
    const std::vector<std::string> left = entries(dir);
    EXPECT_TRUE(left.empty()) << "left in the output directory: " << left.front();
}

// A signal that arrives as soon as the handlers exist (installed from .preinit_array, before the
// libraries' initialisers and the flag parsing) ends the run like one during the job.
TEST(CliInterrupt, SignalDuringStartupEndsLikeOneDuringTheJob) {
    for (int attempt = 0; attempt < 3; ++attempt) {
        test::TempDir dir;
        test::TempDir logDir;
        const std::string errFile = logDir.path("stderr.txt");
        Child child({"render", test::cornellScenePath(), "--mode", "path", "-o", dir.path("out.exr"),
                     "--width", "2048", "--height", "2048", "--spp", "256"},
                    errFile);
        const auto end = Clock::now() + kStartTimeout;
        while (!catches(child.pid(), SIGTERM) && Clock::now() < end) std::this_thread::yield();
        ASSERT_TRUE(catches(child.pid(), SIGTERM)) << "the handlers never appeared";
        child.signal(SIGTERM);
        const int st = child.waitUntil(Clock::now() + kStopDeadline);
        ASSERT_NE(st, -1) << "still running after SIGTERM at startup";
        ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
        EXPECT_EQ(WEXITSTATUS(st), 143);
        EXPECT_EQ(readFile(errFile), "vdb_bake: interrupted by SIGTERM\n");
        EXPECT_TRUE(entries(dir).empty());
    }
}

// SIGKILL runs no handler: the temporary file of the write it stops stays (".out.tmpPID-N.vdb",
// named with the writer's process id). The next write of the same output removes it, as its
// process is gone; a temporary file of a live process, and one of another output, are kept.
TEST(CliInterrupt, TheTemporaryFileOfAKilledWriteIsRemovedByTheNextWrite) {
    test::TempDir dir;
    test::TempDir logDir;
    const std::string errFile = logDir.path("stderr.txt");
    // Resolution 300: a write of ~1 s (SecondSignalDuringTheWriteLeavesNoTemporaryFile).
    Child child({"voxelize", test::cornellScenePath(), "-o", dir.path("out.vdb"), "--resolution", "300"}, errFile);
    const pid_t pid = child.pid();
    const auto end = Clock::now() + kStartTimeout;
    while (entries(dir).empty() && Clock::now() < end)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const std::vector<std::string> seen = entries(dir);
    ASSERT_EQ(seen.size(), 1u) << "no temporary file appeared; stderr: " << readFile(errFile);
    EXPECT_EQ(seen.front().rfind(".out.tmp" + std::to_string(pid) + "-", 0), 0u) << seen.front();
    child.signal(SIGKILL);
    const int st = child.waitUntil(Clock::now() + kStopDeadline);
    ASSERT_NE(st, -1) << "still running after SIGKILL";
    ASSERT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    ASSERT_EQ(entries(dir), seen) << "SIGKILL should have left the temporary file";
    // The test's own process is alive; `pid` is dead (reaped above).
    const std::string live = ".out.tmp" + std::to_string(::getpid()) + "-0.vdb";
    const std::string other = ".other.tmp" + std::to_string(pid) + "-0.vdb";
    std::ofstream(dir.path(live)) << "a write in progress";
    std::ofstream(dir.path(other)) << "another output's";
    test::TempDir log2;
    Child again({"voxelize", test::cornellScenePath(), "-o", dir.path("out.vdb"), "--resolution", "16"},
                log2.path("stderr.txt"));
    const int st2 = again.waitUntil(Clock::now() + kStartTimeout);
    ASSERT_TRUE(WIFEXITED(st2) && WEXITSTATUS(st2) == 0) << readFile(log2.path("stderr.txt"));
    std::vector<std::string> left = entries(dir);
    std::sort(left.begin(), left.end());
    std::vector<std::string> expected{live, other, "out.vdb"};
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(left, expected);
}

}  // namespace
}  // namespace vdb_bake
