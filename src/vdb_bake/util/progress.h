// Progress reporting for long stages (pbrt-style): a bar with ETA on a terminal; otherwise (a
// log file, a pipe) a plain line every 10% once the stage has run a second, so a farm log
// shows long stages without a screenful per quick one; nothing when quiet. Thread-safe;
// updates are rate-limited.
//
// Progress is for stages that know their amount of work (photons, image rows, triangles);
// Activity is for the ones that do not report it (scene import, writing a .vdb through
// OpenVDB): on a terminal it shows the stage name and the elapsed time, redrawn by a
// background thread; otherwise it prints nothing (the stats and --verbose give the times).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

#include "vdb_bake/util/progress_fn.h"

namespace vdb_bake {

class Progress {
public:
    /// Reports to stderr; a bar when stderr is a terminal.
    Progress(std::string label, uint64_t total, bool quiet);
    /// Reports to @p out, drawing a bar when @p tty; without a terminal, lines start after
    /// @p logDelaySeconds (for tests).
    Progress(std::string label, uint64_t total, bool quiet, std::FILE* out, bool tty,
             double logDelaySeconds = 1.0);
    ~Progress();
    void update(uint64_t done);
    /// Prints the final state (100% and elapsed time).
    void finish();

private:
    void print(uint64_t done, bool final);
    std::string mLabel;
    uint64_t mTotal;
    bool mQuiet, mTty, mFinished = false, mPrinted = false;
    std::FILE* mOut;
    double mLogDelay;
    int mLastDecile = -1;
    std::chrono::steady_clock::time_point mStart, mLastPrint;
    std::mutex mMutex;
};

class Activity {
public:
    /// Shows "@p label <elapsed>" on a terminal (stderr) until finish() or destruction.
    Activity(std::string label, bool quiet);
    /// Reports to @p out as if it were a terminal when @p tty; the final line stays only for
    /// stages of at least @p keepSeconds (for tests).
    Activity(std::string label, bool quiet, std::FILE* out, bool tty, double keepSeconds = 0.5);
    ~Activity();  ///< Without finish() (an exception), erases the line.
    Activity(const Activity&) = delete;
    Activity& operator=(const Activity&) = delete;
    /// Stops the redraws; on a terminal leaves "label done in X s" when the stage took at least
    /// half a second, else erases the line (a quick stage need not take a line of the screen).
    void finish();

private:
    void stop(bool done);
    std::string mLabel;
    bool mActive;
    std::FILE* mOut;
    double mKeepSeconds;
    std::chrono::steady_clock::time_point mStart;
    std::mutex mMutex;
    std::condition_variable mWake;
    bool mStop = false;
    std::thread mThread;
};

/// Peak resident set size of this process, bytes.
uint64_t peakRssBytes();
/// Current resident set size of this process, bytes (0 if /proc is unavailable).
uint64_t currentRssBytes();

}  // namespace vdb_bake
