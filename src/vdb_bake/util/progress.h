// Progress reporting for long stages (pbrt-style): a bar with ETA on a terminal, a plain line
// every 10% otherwise, nothing when quiet. Thread-safe; updates are rate-limited.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace vdb_bake {

class Progress {
public:
    Progress(std::string label, uint64_t total, bool quiet);
    ~Progress();
    void update(uint64_t done);
    /// Prints the final state (100% and elapsed time).
    void finish();

private:
    void print(uint64_t done, bool final);
    std::string mLabel;
    uint64_t mTotal;
    bool mQuiet, mTty, mFinished = false;
    int mLastDecile = -1;
    std::chrono::steady_clock::time_point mStart, mLastPrint;
    std::mutex mMutex;
};

/// Peak resident set size of this process, bytes.
uint64_t peakRssBytes();
/// Current resident set size of this process, bytes (0 if /proc is unavailable).
uint64_t currentRssBytes();

}  // namespace vdb_bake
