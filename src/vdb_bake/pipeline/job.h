// What every job (pipeline/voxelize_job.h, bake_job.h, render_job.h, slice_job.h) takes besides
// its options: an observer for progress and log lines, an interrupter to cancel it, a thread
// count and a memory limit.
//
// Pipeline position: the pipeline layer sits on top of scene -> voxelize -> photons -> cache ->
// render. The CLI, the tests, the benchmarks and other programs run the same jobs; a job never
// prints, reads a signal or exits: it reports through JobObserver, stops when its Interrupter
// fires (util/interrupt.h), and throws the library's typed errors (util/error.h).
#pragma once

#include <cstdint>
#include <string>

#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

/// Receives what a job reports while it runs. Every method has an empty default; progress() may
/// be called from any thread, the others from the job's thread.
class JobObserver {
public:
    virtual ~JobObserver() = default;
    /// Whether detail() lines are wanted (the job skips formatting them otherwise).
    virtual bool wantsDetails() const { return false; }
    /// A resolved setting or measurement ("grid: voxel size 0.1 world units ..."), one line.
    virtual void detail(const std::string& line) {}
    /// A line of the run's summary that belongs before a long stage ("baking X: 36 triangles,
    /// ..."), so a terminal shows what is being done while it runs.
    virtual void notice(const std::string& line) {}
    /// Something the user should know that does not stop the job (degenerate triangles skipped).
    virtual void warning(const std::string& line) {}
    /// Stage @p name ended after @p seconds of wall time.
    virtual void stage(const std::string& name, double seconds) {}
    /// A stage of @p total work units begins; @p total 0 means the stage cannot report its
    /// progress (scene import, an OpenVDB write).
    virtual void beginProgress(const std::string& label, uint64_t total) {}
    /// @p done of the current stage's units; any thread.
    virtual void progress(uint64_t done) {}
    /// The stage begun last ended; @p completed false when it is left by an exception.
    virtual void endProgress(bool completed) {}
    /// The job is about to commit its output files (util/atomic_file.h, OutputGroup): an
    /// observer that hands the reports on to another thread returns once they are handed on,
    /// so that an interrupt they cause there (a Python progress callable that raises) still
    /// leaves no file. From the job's thread.
    virtual void beforeCommit() {}
    /// How the front end names option @p name (the library's name, snake_case: "voxel_size") in
    /// the lines it is given: the CLI gives its flag ("--voxel-size"); by default the name.
    virtual std::string optionSpelling(const std::string& name) const { return name; }
};

struct JobContext {
    JobObserver* observer = nullptr;           ///< null: the job reports nothing
    const Interrupter* interrupter = nullptr;  ///< null: the job cannot be cancelled
    int threads = 0;                           ///< worker threads; 0 = all cores
    uint64_t memoryLimit = 0;                  ///< bytes; refused before allocating; 0 = none
    std::string commandLine;                   ///< recorded in written files (`command_line`)
};

/// What a job used of the machine, in every job's stats (stats_json.h writes it the same way for
/// each): the threads it ran with, its peak RSS, its memory estimate and the limit it met.
struct ResourceStats {
    int threads = 0;
    uint64_t peakRssBytes = 0, memoryEstimateBytes = 0, memoryLimitBytes = 0;
};

/// Largest thread count a job accepts.
inline constexpr int kMaxThreads = 65536;

/// Throws UsageError naming --threads for a count outside [0, kMaxThreads].
void validate(const JobContext& context);

}  // namespace vdb_bake
