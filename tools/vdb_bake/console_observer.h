// The vdb_bake CLI's JobObserver: progress bars with ETA on a terminal, plain lines in a log, nothing with quiet
// (util/progress.h); notices on stdout; warnings and, when verbose, details and stage lines on
// stderr with "vdb_bake: " first (util/run_log.h).
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/util/progress.h"
#include "vdb_bake/util/run_log.h"

namespace vdb_bake {

class ConsoleObserver : public JobObserver {
public:
    explicit ConsoleObserver(Verbosity verbosity);
    ~ConsoleObserver() override;
    bool wantsDetails() const override { return mLog.verbose(); }
    void detail(const std::string& line) override;
    void notice(const std::string& line) override;
    void warning(const std::string& line) override;
    void stage(const std::string& name, double seconds) override;
    void beginProgress(const std::string& label, uint64_t total) override;
    void progress(uint64_t done) override;
    void endProgress(bool completed) override;
    /// Options named as flags (flags.h flagSpelling).
    std::string optionSpelling(const std::string& name) const override;

    bool quiet() const { return mLog.quiet(); }
    bool verbose() const { return mLog.verbose(); }

private:
    struct Bar {
        std::unique_ptr<Progress> progress;
        std::unique_ptr<Activity> activity;
    };
    RunLog mLog;
    std::mutex mMutex;  // guards mBars: progress() may run on any thread
    std::vector<Bar> mBars;
};

}  // namespace vdb_bake
