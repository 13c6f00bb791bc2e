// Shared by the fuzz targets: the parsers read files, so each input is written to a file in a
// private scratch directory first. Only vdb_bake::Error may escape a parser; anything else
// (another exception, a crash, a sanitizer report) is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "vdb_bake/util/error.h"

namespace vdb_bake::fuzz {

inline const std::filesystem::path& scratchDir() {
    static const std::filesystem::path dir = [] {
        auto d = std::filesystem::temp_directory_path() / ("vdb_bake_fuzz_" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        std::atexit([] { std::error_code ec; std::filesystem::remove_all(scratchDir(), ec); });
        return d;
    }();
    return dir;
}

inline std::string writeInput(const std::string& name, const uint8_t* data, size_t size) {
    const std::string path = (scratchDir() / name).string();
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
    return path;
}

/// Runs @p parse; a vdb_bake::Error (bad input reported properly) is the expected failure.
template <typename F>
int expectOnlyErrors(F&& parse) {
    try {
        parse();
    } catch (const vdb_bake::Error&) {
    }
    return 0;
}

}  // namespace vdb_bake::fuzz
