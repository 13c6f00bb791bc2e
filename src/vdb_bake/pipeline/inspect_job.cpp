#include "vdb_bake/pipeline/inspect_job.h"

#include "vdb_bake/pipeline/job_support.h"

namespace vdb_bake {

FileReport inspectJob(const std::string& path, const JobContext& context) {
    using namespace detail;
    return runJob(
        context, [] {},
        [&](std::chrono::steady_clock::time_point t0, const JobReport& report) {
            ProgressScope reading(report, "read", 0);
            FileReport r = inspectFile(path);
            reading.finish();
            report.stage("read", secondsSince(t0));
            report.stage("total", secondsSince(t0));
            return r;
        });
}

}  // namespace vdb_bake
