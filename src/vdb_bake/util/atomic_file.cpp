#include "vdb_bake/util/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"

namespace fs = std::filesystem;

namespace vdb_bake {

namespace {
// Temporary files of live AtomicOutputs, for removePendingTempFiles().
std::mutex gPendingMutex;
std::set<std::string>& pending() {
    static std::set<std::string>* s = new std::set<std::string>;  // never destroyed: the
    return *s;  // watchdog may run while static destructors do
}
void setPending(const std::string& path, bool on) {
    std::lock_guard<std::mutex> lock(gPendingMutex);
    if (on)
        pending().insert(path);
    else
        pending().erase(path);
}
}  // namespace

void removePendingTempFiles() {
    std::lock_guard<std::mutex> lock(gPendingMutex);
    for (const std::string& p : pending()) std::remove(p.c_str());
    pending().clear();
}

void checkWritable(const std::string& path) {
    if (path.empty()) throw UsageError("output path is empty");
    fs::path p(path);
    std::error_code ec;
    if (fs::is_directory(p, ec)) throw InputError(path + ": is a directory");
    fs::path dir = p.parent_path();
    if (dir.empty()) dir = ".";
    if (!fs::is_directory(dir, ec))
        throw InputError(path + ": directory '" + dir.string() + "' does not exist");
    if (::access(dir.c_str(), W_OK) != 0)
        throw InputError(path + ": directory '" + dir.string() + "' is not writable");
}

bool samePath(const std::string& a, const std::string& b) {
    std::error_code ec;
    if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
    return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec) && !ec;
}

void checkNotOverwriting(const std::string& output, const std::string& flag,
                         const std::string& input, const std::string& what) {
    if (!output.empty() && !input.empty() && samePath(output, input))
        throw UsageError(flag + ": " + output + " is also " + what);
}

AtomicOutput::AtomicOutput(std::string finalPath, const Interrupter* interrupter)
    : mFinalPath(std::move(finalPath)), mInterrupter(interrupter) {
    checkWritable(mFinalPath);
    fs::path p(mFinalPath);
    fs::path dir = p.parent_path();
    // Keep the extension last: image writers pick the format from it.
    std::string name = "." + p.stem().string() + ".tmp" + std::to_string(::getpid()) +
                       p.extension().string();
    mTempPath = (dir.empty() ? fs::path(name) : dir / name).string();
    setPending(mTempPath, true);
}

AtomicOutput::~AtomicOutput() {
    if (!mCommitted) std::remove(mTempPath.c_str());
    setPending(mTempPath, false);
}

void AtomicOutput::commit() {
    // A signal that arrived while the file was written (a stage that does not poll) still
    // leaves no output: the destructor removes the temporary file.
    checkInterrupt(mInterrupter);
    if (std::rename(mTempPath.c_str(), mFinalPath.c_str()) != 0) {
        int err = errno;
        std::remove(mTempPath.c_str());
        throw InputError(mFinalPath + ": cannot write: " + std::strerror(err));
    }
    mCommitted = true;
    setPending(mTempPath, false);
}

void writeFileAtomic(const std::string& path, const std::string& contents,
                     const Interrupter* interrupter) {
    AtomicOutput out(path, interrupter);
    {
        std::ofstream f(out.tempPath(), std::ios::binary);
        f << contents;
        f.close();
        if (!f) throw InputError(path + ": cannot write");
    }
    out.commit();
}

}  // namespace vdb_bake
