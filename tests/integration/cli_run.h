// Runs the vdb_bake CLI (test::vdbBakeExe()) for the CLI
// tests, with stdout and stderr captured (neither is a terminal).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.h"

namespace vdb_bake::test {

struct CmdResult {
    int code = -1;  ///< exit status; -1 when a signal ended the process
    std::string out, err;
    int signal = 0;         ///< the signal that ended it (runArgs only)
    bool timedOut = false;  ///< runArgs killed it at its deadline
};

/// @p err without the progress lines a stage prints to a log once it has run a second
/// (util/progress.cpp: `photons: 40% (ETA 3.0s)`, `photons: done in 1.1s`): how many appear
/// depends on the machine's speed, so a test of what else is on stderr removes them first.
inline std::string withoutProgressLines(const std::string& err) {
    static const std::regex progress(R"(^[A-Za-z][\w +-]*: (\d+% \(ETA [0-9.]+s\)|done in [0-9.]+s|started)$)");
    std::istringstream in(err);
    std::string line, kept;
    while (std::getline(in, line))
        if (!std::regex_match(line, progress)) kept += line + "\n";
    return kept;
}

/// Runs `vdb_bake ARGS` through the shell; stderr goes through a file in @p dir (removed after).
inline CmdResult run(const std::string& args, const TempDir& dir) {
    const std::string errFile = dir.path("stderr.txt");
    const std::string cmd = test::vdbBakeExe() + " " + args + " 2>" + errFile;
    CmdResult r;
    FILE* p = ::popen(cmd.c_str(), "r");
    std::array<char, 4096> buf{};
    size_t n;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
    const int status = ::pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(errFile);
    r.err.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    std::filesystem::remove(errFile);
    return r;
}

/// Runs `vdb_bake ARGS...` without a shell, so every argument arrives as written (an empty one,
/// one with blanks), in directory @p cwd with stdin from /dev/null, stdout and stderr captured.
/// A run still going after @p timeoutSeconds is killed (SIGKILL) and reported as timedOut.
/// Safe to call from several threads at once (the pipes are close-on-exec).
inline CmdResult runArgs(const std::vector<std::string>& args, const std::string& cwd,
                         double timeoutSeconds) {
    CmdResult r;
    int outPipe[2], errPipe[2];
    if (::pipe2(outPipe, O_CLOEXEC) != 0) return r;
    if (::pipe2(errPipe, O_CLOEXEC) != 0) {
        ::close(outPipe[0]);
        ::close(outPipe[1]);
        return r;
    }
    std::vector<std::string> argv = {test::vdbBakeExe()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> cargv;
    for (auto& a : argv) cargv.push_back(a.data());
    cargv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, outPipe[1], 1);
    posix_spawn_file_actions_adddup2(&actions, errPipe[1], 2);
    posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
    pid_t pid = -1;
    const int spawned = ::posix_spawn(&pid, cargv[0], &actions, nullptr, cargv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(outPipe[1]);
    ::close(errPipe[1]);
    if (spawned != 0) {
        ::close(outPipe[0]);
        ::close(errPipe[0]);
        r.err = "posix_spawn failed";
        return r;
    }
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(timeoutSeconds));
    pollfd fds[2] = {{outPipe[0], POLLIN, 0}, {errPipe[0], POLLIN, 0}};
    std::string* sinks[2] = {&r.out, &r.err};
    int open = 2;
    std::array<char, 4096> buf{};
    while (open > 0) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                              deadline - std::chrono::steady_clock::now())
                              .count();
        if (left <= 0 && !r.timedOut) {
            ::kill(pid, SIGKILL);  // its pipes close as it dies
            r.timedOut = true;
        }
        if (::poll(fds, 2, r.timedOut ? 1000 : int(std::min<long long>(left, 1000))) < 0) {
            if (errno == EINTR) continue;
            break;
        }
        for (int k = 0; k < 2; ++k) {
            if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            const ssize_t n = ::read(fds[k].fd, buf.data(), buf.size());
            if (n > 0) {
                sinks[k]->append(buf.data(), size_t(n));
            } else if (n == 0 || errno != EINTR) {
                ::close(fds[k].fd);
                fds[k].fd = -1;
                --open;
            }
        }
    }
    for (auto& f : fds)
        if (f.fd >= 0) ::close(f.fd);
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
    return r;
}

}  // namespace vdb_bake::test
