#include "console_observer.h"

#include "flags.h"

#include <cstdio>

namespace vdb_bake {

ConsoleObserver::ConsoleObserver(Verbosity verbosity) : mLog(verbosity) {}

ConsoleObserver::~ConsoleObserver() = default;

void ConsoleObserver::detail(const std::string& line) { mLog.detail("%s", line.c_str()); }

void ConsoleObserver::notice(const std::string& line) {
    if (mLog.quiet()) return;
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
}

void ConsoleObserver::warning(const std::string& line) {
    if (mLog.quiet()) return;
    std::fprintf(stderr, "vdb_bake: warning: %s\n", line.c_str());
}

void ConsoleObserver::stage(const std::string& name, double seconds) { mLog.stage(name, seconds); }

void ConsoleObserver::beginProgress(const std::string& label, uint64_t total) {
    Bar b;
    if (total) b.progress = std::make_unique<Progress>(label, total, mLog.quiet());
    else b.activity = std::make_unique<Activity>(label, mLog.quiet());
    std::lock_guard<std::mutex> lock(mMutex);
    mBars.push_back(std::move(b));
}

void ConsoleObserver::progress(uint64_t done) {
    // Only the bar begun last is updated.
    std::lock_guard<std::mutex> lock(mMutex);
    if (!mBars.empty() && mBars.back().progress) mBars.back().progress->update(done);
}

void ConsoleObserver::endProgress(bool completed) {
    Bar b;
    {
        std::lock_guard<std::mutex> lock(mMutex);
        if (mBars.empty()) return;
        b = std::move(mBars.back());
        mBars.pop_back();
    }
    if (completed) {
        if (b.progress) b.progress->finish();
        if (b.activity) b.activity->finish();
    }  // b's destructor: an unfinished Activity erases its line
}

std::string ConsoleObserver::optionSpelling(const std::string& name) const {
    return cli::flagSpelling(name);
}

}  // namespace vdb_bake
