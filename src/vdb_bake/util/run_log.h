// What a command prints about itself: nothing (--quiet), its summary (default), or in addition
// the resolved settings, thread count, memory estimate and the time of every stage
// (--verbose).
//
// Pipeline position: utility for the CLI and any driver of the library; it never prints the
// results themselves. Verbose lines go to stderr, "vdb_bake: " first, so stdout stays the
// summary (or JSON) a script reads; stage lines are "vdb_bake: stage NAME: 1.23 s (RSS 84.0
// MiB)" and appear as each stage ends, so a farm log shows where a long run is.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace vdb_bake {

enum class Verbosity { Quiet, Normal, Verbose };

class RunLog {
public:
    explicit RunLog(Verbosity v, std::FILE* out = stderr) : mVerbosity(v), mOut(out) {}
    bool quiet() const { return mVerbosity == Verbosity::Quiet; }
    bool verbose() const { return mVerbosity == Verbosity::Verbose; }

    /// With --verbose, prints "vdb_bake: " + the formatted text + newline.
    void detail(const char* format, ...) const __attribute__((format(printf, 2, 3)));
    /// Records a stage's wall time; with --verbose prints its line with the current RSS.
    void stage(const std::string& name, double seconds);
    const std::vector<std::pair<std::string, double>>& stages() const { return mStages; }

private:
    Verbosity mVerbosity;
    std::FILE* mOut;
    std::vector<std::pair<std::string, double>> mStages;
};

}  // namespace vdb_bake
