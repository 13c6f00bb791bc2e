// Runs the vdb_bake CLI (test::vdbBakeExe()) for the CLI
// tests, with stdout and stderr captured (neither is a terminal).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "test_util.h"

namespace vdb_bake::test {

struct CmdResult {
    int code = -1;
    std::string out, err;
};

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

}  // namespace vdb_bake::test
