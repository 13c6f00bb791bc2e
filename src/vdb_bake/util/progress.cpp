#include "vdb_bake/util/progress.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

namespace vdb_bake {

Progress::Progress(std::string label, uint64_t total, bool quiet)
    : mLabel(std::move(label)), mTotal(total ? total : 1), mQuiet(quiet),
      mTty(::isatty(STDERR_FILENO) == 1), mStart(std::chrono::steady_clock::now()),
      mLastPrint(mStart) {}

Progress::~Progress() {
    if (!mFinished && mTty && !mQuiet) std::fputc('\n', stderr);
}

void Progress::update(uint64_t done) {
    if (mQuiet) return;
    std::unique_lock<std::mutex> lock(mMutex, std::try_to_lock);
    if (!lock.owns_lock()) return;
    const auto now = std::chrono::steady_clock::now();
    if (mTty) {
        if (now - mLastPrint < std::chrono::milliseconds(200)) return;
    } else {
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
    print(mTotal, true);
}

void Progress::print(uint64_t done, bool final) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
    const double frac = double(done) / double(mTotal);
    const double eta = frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
    if (mTty) {
        constexpr int kWidth = 30;
        const int fill = int(frac * kWidth);
        std::string bar(size_t(fill), '=');
        if (fill < kWidth) bar += '>';
        bar.resize(kWidth, ' ');
        if (final)
            std::fprintf(stderr, "\r%s [%s] 100%% %.1fs\033[K\n", mLabel.c_str(), bar.c_str(), elapsed);
        else
            std::fprintf(stderr, "\r%s [%s] %3d%% ETA %.1fs\033[K", mLabel.c_str(), bar.c_str(),
                         int(frac * 100), eta);
    } else {
        if (final)
            std::fprintf(stderr, "%s: done in %.1fs\n", mLabel.c_str(), elapsed);
        else
            std::fprintf(stderr, "%s: %d%% (ETA %.1fs)\n", mLabel.c_str(), int(frac * 100), eta);
    }
    std::fflush(stderr);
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
