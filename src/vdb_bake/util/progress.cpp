#include "vdb_bake/util/progress.h"

#include <sys/resource.h>
#include <unistd.h>

#include <fstream>

namespace vdb_bake {

namespace {
double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

Progress::Progress(std::string label, uint64_t total, bool quiet)
    : Progress(std::move(label), total, quiet, stderr, ::isatty(STDERR_FILENO) == 1) {}

Progress::Progress(std::string label, uint64_t total, bool quiet, std::FILE* out, bool tty,
                   double logDelaySeconds)
    : mLabel(std::move(label)),
      mTotal(total ? total : 1),
      mQuiet(quiet),
      mTty(tty),
      mOut(out),
      mLogDelay(logDelaySeconds),
      mStart(std::chrono::steady_clock::now()),
      mLastPrint(mStart) {}

Progress::~Progress() {
    if (!mFinished && mTty && !mQuiet) std::fputc('\n', mOut);
}

void Progress::update(uint64_t done) {
    if (mQuiet) return;
    std::unique_lock<std::mutex> lock(mMutex, std::try_to_lock);
    if (!lock.owns_lock() || mFinished) return;
    done = std::min(done, mTotal);
    const auto now = std::chrono::steady_clock::now();
    if (mTty) {
        if (now - mLastPrint < std::chrono::milliseconds(200)) return;
    } else {
        if (now - mStart < std::chrono::duration<double>(mLogDelay)) return;
        const int decile = int(10 * done / mTotal);
        if (decile <= mLastDecile || decile >= 10) return;
        mLastDecile = decile;
    }
    mLastPrint = now;
    print(done, false);
}

void Progress::finish() {
    if (mQuiet || mFinished) return;
    std::lock_guard<std::mutex> lock(mMutex);
    mFinished = true;
    if (mTty || mPrinted || secondsSince(mStart) >= mLogDelay) print(mTotal, true);
}

void Progress::print(uint64_t done, bool final) {
    const double elapsed = secondsSince(mStart);
    const double frac = double(done) / double(mTotal);
    const double eta = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
    if (mTty) {
        constexpr int kWidth = 30;
        const int fill = int(frac * kWidth);
        std::string bar(size_t(fill), '=');
        if (fill < kWidth) bar += '>';
        bar.resize(kWidth, ' ');
        if (final)
            std::fprintf(mOut, "\r%s [%s] 100%% %.1fs\033[K\n", mLabel.c_str(), bar.c_str(),
                         elapsed);
        else if (frac > 0)
            std::fprintf(mOut, "\r%s [%s] %3d%% ETA %.1fs\033[K", mLabel.c_str(), bar.c_str(),
                         int(frac * 100), eta);
        else
            std::fprintf(mOut, "\r%s [%s]   0%% %.1fs\033[K", mLabel.c_str(), bar.c_str(), elapsed);
    } else {
        if (final)
            std::fprintf(mOut, "%s: done in %.1fs\n", mLabel.c_str(), elapsed);
        else if (frac > 0)
            std::fprintf(mOut, "%s: %d%% (ETA %.1fs)\n", mLabel.c_str(), int(frac * 100), eta);
        else
            std::fprintf(mOut, "%s: started\n", mLabel.c_str());
    }
    std::fflush(mOut);
    mPrinted = true;
}

Activity::Activity(std::string label, bool quiet)
    : Activity(std::move(label), quiet, stderr, ::isatty(STDERR_FILENO) == 1) {}

Activity::Activity(std::string label, bool quiet, std::FILE* out, bool tty, double keepSeconds)
    : mLabel(std::move(label)),
      mActive(tty && !quiet),
      mOut(out),
      mKeepSeconds(keepSeconds),
      mStart(std::chrono::steady_clock::now()) {
    if (!mActive) return;
    auto draw = [this] {
        std::fprintf(mOut, "\r%s ... %.1fs\033[K", mLabel.c_str(), secondsSince(mStart));
        std::fflush(mOut);
    };
    draw();
    // Redraws the elapsed time; the work itself (an OpenVDB write, an import) cannot report.
    mThread = std::thread([this, draw] {
        std::unique_lock<std::mutex> lock(mMutex);
        while (!mWake.wait_for(lock, std::chrono::milliseconds(250), [this] { return mStop; }))
            draw();
    });
}

Activity::~Activity() {
    stop(false);
}

void Activity::finish() {
    stop(true);
}

void Activity::stop(bool done) {
    if (!mActive) return;
    {
        std::lock_guard<std::mutex> lock(mMutex);
        mStop = true;
    }
    mWake.notify_all();
    mThread.join();
    mActive = false;
    if (done && secondsSince(mStart) >= mKeepSeconds)
        std::fprintf(mOut, "\r%s done in %.1fs\033[K\n", mLabel.c_str(), secondsSince(mStart));
    else
        std::fprintf(mOut, "\r\033[K");
    std::fflush(mOut);
}

uint64_t peakRssBytes() {
    struct rusage ru {};
    ::getrusage(RUSAGE_SELF, &ru);
    return uint64_t(ru.ru_maxrss) * 1024u;
}

uint64_t currentRssBytes() {
    std::ifstream statm("/proc/self/statm");
    uint64_t sizePages = 0, residentPages = 0;
    if (!(statm >> sizePages >> residentPages)) return 0;
    return residentPages * uint64_t(::sysconf(_SC_PAGESIZE));
}

}  // namespace vdb_bake
