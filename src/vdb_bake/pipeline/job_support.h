// Helpers the jobs share (pipeline/*.cpp): formatted observer lines, progress scopes, stage
// timers and the job's thread arena. Not needed by callers of the jobs.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <memory>

#include <tbb/task_arena.h>

#include "vdb_bake/pipeline/job.h"
#include "vdb_bake/scene/scene.h"
#include "vdb_bake/util/progress_fn.h"

namespace vdb_bake::detail {

/// The observer of a JobContext, or a silent one.
class JobReport {
public:
    explicit JobReport(const JobContext& context);
    bool details() const { return mObserver && mObserver->wantsDetails(); }
    /// printf-style detail line (formatted only when details() is true).
    void detail(const char* format, ...) const __attribute__((format(printf, 2, 3)));
    void notice(const char* format, ...) const __attribute__((format(printf, 2, 3)));
    void warning(const std::string& line) const;
    void stage(const std::string& name, double seconds) const;
    JobObserver* observer() const { return mObserver; }

private:
    /// @p line with its marked option names (util/error.h) as the observer spells them.
    std::string spelled(const std::string& line) const;
    JobObserver* mObserver;
};

/// beginProgress() on construction, endProgress() on finish() or destruction (then as not
/// completed).
class ProgressScope {
public:
    ProgressScope(const JobReport& report, const std::string& label, uint64_t total);
    ~ProgressScope();
    ProgressScope(const ProgressScope&) = delete;
    ProgressScope& operator=(const ProgressScope&) = delete;
    /// The callback for library calls (voxelize, photons, render): forwards `done`.
    ProgressFn fn() const;
    void finish();

private:
    JobObserver* mObserver;
    bool mOpen = true;
};

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Runs @p fn in a TBB arena of @p threads (0 = all cores): every parallel loop of the job
/// (ours, OpenVDB's, Embree's build) runs in it, so two jobs running at once in one process (two
/// Python threads) each keep their own count. A process-wide tbb::global_control would make
/// both take the smaller.
template <typename Fn>
auto withThreadLimit(int threads, Fn&& fn) {
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    return arena.execute([&] { return fn(); });
}

/// Runs a job: checks @p context, runs @p checks (what can be refused before anything is loaded),
/// then returns body(t0, report) under the job's thread limit, t0 being the job's start.
template <typename Checks, typename Body>
auto runJob(const JobContext& context, Checks&& checks, Body&& body) {
    const auto t0 = std::chrono::steady_clock::now();
    validate(context);
    checks();
    return withThreadLimit(context.threads, [&] { return body(t0, JobReport(context)); });
}

/// The start of a job that loads its scene: the thread count as a detail line, then the scene
/// (pipeline/scene_job.h).
Scene loadJobScene(const std::string& path, const JobContext& context, const JobReport& report);

/// The thread count jobs run with now (what a job inside withThreadLimit() uses).
int jobThreads();

/// An output file of a job and the flag that named it.
struct OutputFile {
    std::string path, flag;
};

/// Throws UsageError when an output is one of the files @p scene was read from, or two outputs
/// are the same file (an output path equal to an input would destroy the input).
void checkOutputsAgainstScene(const std::vector<OutputFile>& outputs, const Scene& scene);
/// Throws UsageError when two of @p outputs name the same file.
void checkDistinctOutputs(const std::vector<OutputFile>& outputs);
/// Throws UsageError naming @p flag when @p path (if given) does not end in @p extension (".vdb",
/// ".vdbshard"; any letter case): Blender, Houdini and `merge` pick their reader by it, so a
/// cache written as `out.png` would be a file no client opens as what it is. @p what names it.
void checkOutputExtension(const std::string& path, const std::string& flag, const char* extension,
                          const char* what);

/// The process's memory now plus @p stageBytes the coming stages are estimated to add; throws
/// BudgetError naming --memory-limit and @p what when over @p limit (0 = no limit).
uint64_t checkBudget(uint64_t limit, uint64_t stageBytes, const std::string& what);

/// "memory estimate: 473 MiB peak (WHAT), no --memory-limit" as a detail line.
void reportMemory(const JobReport& report, uint64_t estimate, uint64_t limit,
                  const std::string& what);

}  // namespace vdb_bake::detail
