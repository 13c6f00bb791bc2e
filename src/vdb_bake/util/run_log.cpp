#include "vdb_bake/util/run_log.h"

#include <cstdarg>

#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"

namespace vdb_bake {

void RunLog::detail(const char* format, ...) const {
    if (!verbose()) return;
    char buf[2048];
    va_list args;
    va_start(args, format);
    std::vsnprintf(buf, sizeof buf, format, args);
    va_end(args);
    std::fprintf(mOut, "vdb_bake: %s\n", buf);
    std::fflush(mOut);
}

void RunLog::stage(const std::string& name, double seconds) {
    mStages.emplace_back(name, seconds);
    if (!verbose()) return;
    std::fprintf(mOut, "vdb_bake: stage %s: %.3f s (RSS %s)\n", name.c_str(), seconds,
                 formatBytes(currentRssBytes()).c_str());
    std::fflush(mOut);
}

}  // namespace vdb_bake
