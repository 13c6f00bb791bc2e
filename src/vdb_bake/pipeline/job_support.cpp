#include "vdb_bake/pipeline/job_support.h"

#include <cctype>
#include <cstdarg>
#include <cstdio>
#include <filesystem>

#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/util/memory_budget.h"
#include "vdb_bake/util/progress.h"

namespace vdb_bake {

void validate(const JobContext& c) {
    if (c.threads < 0) throw UsageError(VDB_OPT("threads") ": must be >= 0 (0 = all cores)");
    if (c.threads > kMaxThreads)
        throw UsageError(VDB_OPT("threads") ": at most " + std::to_string(kMaxThreads) + ", got " +
                         std::to_string(c.threads));
}

namespace detail {

namespace {

std::string vformat(const char* format, va_list args) {
    va_list again;
    va_copy(again, args);
    const int n = std::vsnprintf(nullptr, 0, format, args);
    std::string line(n > 0 ? size_t(n) : 0, '\0');
    if (n > 0) std::vsnprintf(line.data(), line.size() + 1, format, again);
    va_end(again);
    return line;
}

// What input file @p in is to @p scene, for the message of an output that would replace it.
std::string inputFileRole(const Scene& scene, const std::string& in) {
    if (in == scene.sourcePath) return "the scene file";
    std::string ext = std::filesystem::path(in).extension().string();
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".mtl") return "a material file (.mtl) of the scene";
    if (isMeshExtension(in)) return "a mesh file of the scene";
    return "a buffer file of the scene's glTF";  // buffers[].uri (gltf_lights.h), any name
}

}  // namespace

JobReport::JobReport(const JobContext& context) : mObserver(context.observer) {}

void JobReport::detail(const char* format, ...) const {
    if (!details()) return;
    va_list args;
    va_start(args, format);
    const std::string line = vformat(format, args);
    va_end(args);
    mObserver->detail(spelled(line));
}

void JobReport::notice(const char* format, ...) const {
    if (!mObserver) return;
    va_list args;
    va_start(args, format);
    const std::string line = vformat(format, args);
    va_end(args);
    mObserver->notice(spelled(line));
}

void JobReport::warning(const std::string& line) const {
    if (mObserver) mObserver->warning(spelled(line));
}

std::string JobReport::spelled(const std::string& line) const {
    return spellOptions(
        line, [this](const std::string& name) { return mObserver->optionSpelling(name); });
}

void JobReport::stage(const std::string& name, double seconds) const {
    if (mObserver) mObserver->stage(name, seconds);
}

ProgressScope::ProgressScope(const JobReport& report, const std::string& label, uint64_t total)
    : mObserver(report.observer()) {
    if (mObserver) mObserver->beginProgress(label, total);
}

ProgressScope::~ProgressScope() {
    if (mOpen && mObserver) mObserver->endProgress(false);
}

ProgressFn ProgressScope::fn() const {
    if (!mObserver) return {};
    JobObserver* o = mObserver;
    return [o](uint64_t done, uint64_t) { o->progress(done); };
}

void ProgressScope::finish() {
    if (mOpen && mObserver) mObserver->endProgress(true);
    mOpen = false;
}

Scene loadJobScene(const std::string& path, const JobContext& context, const JobReport& report) {
    report.detail("threads: %d (%s)", jobThreads(),
                  context.threads ? VDB_OPT("threads") : "all cores");
    return loadSceneJob(path, context);
}

int jobThreads() {
    return tbb::this_task_arena::max_concurrency();
}

void checkDistinctOutputs(const std::vector<OutputFile>& outputs) {
    // Every pair, two of the same flag too (render -o a.png -o ./a.png): as resolved files
    // (samePath), so a second name for the same file (./a.png, a symlink, a hard link) is caught.
    for (size_t i = 0; i < outputs.size(); ++i)
        for (size_t j = 0; j < i; ++j)
            checkNotOverwriting(
                outputs[i].path, outputs[i].flag, outputs[j].path,
                "the file given to " + outputs[j].flag +
                    (outputs[i].path == outputs[j].path ? std::string() : " " + outputs[j].path));
}

void checkOutputExtension(const std::string& path, const std::string& flag, const char* extension,
                          const char* what) {
    if (path.empty()) return;
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != extension) {
        // ".vdb" alone is a hidden file's name with no extension (std::filesystem): say that.
        std::string name = std::filesystem::path(path).filename().string();
        for (char& ch : name) ch = char(std::tolower(static_cast<unsigned char>(ch)));
        if (name == extension)
            throw UsageError(flag + ": " + path + " has no file name before " + extension + " (" +
                             what + ")");
        throw UsageError(flag + ": " + path + " must end in " + extension + " (" + what + ")");
    }
}

void checkOutputsAgainstScene(const std::vector<OutputFile>& outputs, const Scene& scene) {
    for (const auto& o : outputs)
        for (const auto& in : scene.inputFiles)
            checkNotOverwriting(o.path, o.flag, in, inputFileRole(scene, in));
    // Image textures are inputs too (decoded when the scene loads, and named by the scene file
    // for the next run), so an output must not replace one (render -o albedo.png of its own
    // texture).
    for (const auto& m : scene.materials) {
        if (!m.albedoTexture.empty() && !m.albedoTexture.embedded)
            for (const auto& o : outputs)
                checkNotOverwriting(o.path, o.flag, m.albedoTexture.file,
                                    "the texture of material '" + m.name + "'");
        if (!m.metallicRoughnessTexture.empty() && !m.metallicRoughnessTexture.embedded)
            for (const auto& o : outputs)
                checkNotOverwriting(o.path, o.flag, m.metallicRoughnessTexture.file,
                                    "the metallicRoughnessTexture of material '" + m.name + "'");
        if (!m.emissionTexture.empty() && !m.emissionTexture.embedded)
            for (const auto& o : outputs)
                checkNotOverwriting(o.path, o.flag, m.emissionTexture.file,
                                    "the emission texture of material '" + m.name + "'");
    }
}

uint64_t checkBudget(uint64_t limit, uint64_t stageBytes, const std::string& what) {
    // The estimates replay glibc with its thresholds pinned (util/memory_budget.h); each
    // estimate pins them before it allocates, and a stage estimated without one (merge's sums)
    // from here on.
    pinMallocThresholds();
    const uint64_t total = currentRssBytes() + stageBytes;
    checkMemoryBudget(total, limit, what);
    // Without a limit, a run that cannot fit in the machine would end in swapping or the OOM
    // killer after the work: refuse it now.
    const uint64_t machine = physicalMemoryBytes();
    if (machine && total > machine)
        throw BudgetError("estimated peak memory " + formatBytes(total) + " (" + what +
                          ") is more than this machine's memory (" + formatBytes(machine) +
                          "); nothing was done");
    return total;
}

void reportMemory(const JobReport& report, uint64_t estimate, uint64_t limit,
                  const std::string& what) {
    report.detail("memory estimate: %s peak (%s)%s%s", formatBytes(estimate).c_str(), what.c_str(),
                  limit ? ", " VDB_OPT("memory_limit") " " : ", no " VDB_OPT("memory_limit"),
                  limit ? formatBytes(limit).c_str() : "");
}

}  // namespace detail
}  // namespace vdb_bake
