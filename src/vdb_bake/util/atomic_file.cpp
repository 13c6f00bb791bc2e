#include "vdb_bake/util/atomic_file.h"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"

namespace fs = std::filesystem;

namespace vdb_bake {

namespace {

// Temporary files of live AtomicOutputs, for removePendingTempFiles(), which a signal handler
// calls: a fixed array of slots (static storage, trivially destructible, so it outlives static
// destructors), each claimed with a compare-exchange, never a lock or an allocation.
constexpr int kMaxPending = 64;
struct PendingSlot {
    std::atomic<int> state;  // 0 free, 1 being filled, 2 pending (path valid)
    char path[PATH_MAX];
};
PendingSlot gPending[kMaxPending];
static_assert(std::atomic<int>::is_always_lock_free, "the registry is read from signal handlers");

int registerPending(const std::string& path) {
    if (path.size() >= PATH_MAX) return -1;  // cannot be created anyway (ENAMETOOLONG)
    for (int i = 0; i < kMaxPending; ++i) {
        int expected = 0;
        if (gPending[i].state.compare_exchange_strong(expected, 1, std::memory_order_acquire)) {
            std::memcpy(gPending[i].path, path.c_str(), path.size() + 1);
            gPending[i].state.store(2, std::memory_order_release);
            return i;
        }
    }
    throw Error("more than " + std::to_string(kMaxPending) + " output files open at once");
}

void unregisterPending(int slot) {
    if (slot >= 0) gPending[slot].state.store(0, std::memory_order_release);
}

std::string errnoText(int err) {
    return std::strerror(err);
}

// Longest file name the directory takes (NAME_MAX, 255 on Linux file systems).
size_t maxNameLength(const fs::path& dir) {
    const long n = ::pathconf(dir.empty() ? "." : dir.c_str(), _PC_NAME_MAX);
    return n > 0 ? size_t(n) : 255;
}

std::atomic<unsigned> gTempCounter{0};

}  // namespace

void removePendingTempFiles() noexcept {
    for (PendingSlot& s : gPending)
        if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);
}

void writeAll(int fd, const void* bytes, size_t size, const std::string& name) {
    const char* p = static_cast<const char*>(bytes);
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) throw InputError(name + ": cannot write: " + errnoText(n < 0 ? errno : ENOSPC));
        p += n;
        size -= size_t(n);
    }
}

void checkWritable(const std::string& path, const char* flag) {
    if (path.empty()) throw UsageError("output path is empty");
    fs::path p(path);
    std::error_code ec;
    if (fs::is_directory(p, ec))
        throw UsageError((flag ? std::string(flag) + ": " : std::string()) + path +
                         " is a directory, not a file name");
    struct stat st;
    if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
        throw InputError(path +
                         ": exists and is not a regular file (a device, FIFO or socket); "
                         "vdb_bake replaces only regular files");
    fs::path dir = p.parent_path();
    if (dir.empty()) dir = ".";
    if (!fs::is_directory(dir, ec))
        throw InputError(path + ": directory '" + dir.string() + "' does not exist");
    if (::access(dir.c_str(), W_OK) != 0)
        throw InputError(path + ": directory '" + dir.string() + "' is not writable");
}

namespace {

// @p p resolved as far as it exists (symlinks, "..", "."), the rest lexically normalised; the
// lexically normalised absolute path when even that fails.
fs::path resolvedPath(const std::string& p) {
    std::error_code ec;
    // Absolute first: weakly_canonical leaves a relative path none of whose parts exists as it
    // is ("a.png"), while "./a.png" becomes /cwd/a.png.
    const fs::path abs = fs::absolute(p, ec);
    if (ec) return fs::path(p).lexically_normal();
    fs::path r = fs::weakly_canonical(abs, ec);
    return ec ? abs.lexically_normal() : r;
}

}  // namespace

bool samePath(const std::string& a, const std::string& b) {
    if (a == b) return true;
    struct stat sa, sb;
    if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0)
        return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;  // hard links, symlinks too
    return resolvedPath(a) == resolvedPath(b);
}

void checkNotOverwriting(const std::string& output, const std::string& flag,
                         const std::string& input, const std::string& what) {
    if (!output.empty() && !input.empty() && samePath(output, input))
        throw UsageError(flag + ": " + output + " is also " + what);
}

std::optional<long> staleTempPid(const std::string& finalName, const std::string& name,
                                 size_t maxName) {
    const fs::path p(finalName);
    const std::string stem = p.stem().string(), ext = p.extension().string();
    if (name.size() < 1 + 4 + 3 + ext.size() || name[0] != '.' ||
        name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
        return std::nullopt;
    const std::string body = name.substr(1, name.size() - 1 - ext.size());  // NAME.tmpPID-N
    const size_t tmp = body.rfind(".tmp");
    if (tmp == std::string::npos) return std::nullopt;
    const std::string head = body.substr(0, tmp), tail = body.substr(tmp + 4);
    const size_t dash = tail.find('-');
    if (dash == std::string::npos || dash == 0 || dash + 1 == tail.size() || dash > 9 ||
        tail.find_first_not_of("0123456789-") != std::string::npos ||
        tail.find('-', dash + 1) != std::string::npos)
        return std::nullopt;
    // NAME is the output's stem, or (in a name of the longest length) a shortened stem.
    if (head != stem && !(name.size() == maxName && stem.compare(0, head.size(), head) == 0))
        return std::nullopt;
    return std::stol(tail.substr(0, dash));
}

void removeStaleTempFiles(const std::string& finalPath) {
    const fs::path p(finalPath);
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    const std::string finalName = p.filename().string();
    const size_t maxName = maxNameLength(dir);
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        const std::optional<long> pid = staleTempPid(finalName, name, maxName);
        if (!pid || *pid <= 0 || *pid == long(::getpid())) continue;
        // kill(pid, 0): ESRCH = no such process. EPERM (alive, another user's) keeps the file.
        if (::kill(pid_t(*pid), 0) == 0 || errno != ESRCH) continue;
        struct stat st;
        if (::lstat(it->path().c_str(), &st) == 0 && S_ISREG(st.st_mode))
            ::unlink(it->path().c_str());
    }
}

AtomicOutput::AtomicOutput(std::string finalPath, const Interrupter* interrupter)
    : mFinalPath(std::move(finalPath)), mInterrupter(interrupter) {
    checkWritable(mFinalPath);
    const fs::path p(mFinalPath);
    const fs::path dir = p.parent_path();
    // A run killed while it wrote this output (SIGKILL, a power cut: no handler ran) left its
    // temporary file; it is removed now, if the process that wrote it is gone.
    removeStaleTempFiles(mFinalPath);
    // ".NAME.tmpPID-N.EXT": hidden, unique within the process, extension last (image writers
    // pick the format from it). NAME is shortened so a legal final name of NAME_MAX bytes
    // still gets a legal temporary name.
    const std::string tag = ".tmp" + std::to_string(::getpid()) + "-" +
                            std::to_string(gTempCounter.fetch_add(1)) + p.extension().string();
    std::string stem = p.stem().string();
    const size_t limit = maxNameLength(dir);
    if (1 + stem.size() + tag.size() > limit)
        stem.resize(limit > 1 + tag.size() ? limit - 1 - tag.size() : 0);
    mTempPath = (dir / ("." + stem + tag)).string();
    mSlot = registerPending(mTempPath);
    // Created here, exclusively (never through a stale file or a planted symlink), so the
    // writers only reopen it.
    int fd = ::open(mTempPath.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno == EEXIST) {  // left by a killed run that had our process id
        ::unlink(mTempPath.c_str());
        fd = ::open(mTempPath.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    }
    if (fd < 0) {
        const int err = errno;
        unregisterPending(mSlot);
        throw InputError(mFinalPath + ": cannot write: " + errnoText(err));
    }
    ::close(fd);
}

AtomicOutput::~AtomicOutput() {
    if (!mCommitted) ::unlink(mTempPath.c_str());
    unregisterPending(mSlot);
}

void AtomicOutput::finish(std::optional<uint64_t> writtenBytes) {
    if (mFinished) return;
    const int fd = ::open(mTempPath.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw InputError(mFinalPath + ": cannot write: " + errnoText(errno));
    struct stat st;
    int err = ::fstat(fd, &st) == 0 ? 0 : errno;
    // fsync reports the write-back errors (ENOSPC, EIO) a buffered writer never saw.
    if (!err && ::fsync(fd) != 0 && errno != EINVAL) err = errno;
    ::close(fd);
    if (err) throw InputError(mFinalPath + ": cannot write: " + errnoText(err));
    const uint64_t size = uint64_t(st.st_size);
    if (size == 0)
        throw InputError(mFinalPath + ": cannot write: the file came out empty (disk full?)");
    if (writtenBytes && size != *writtenBytes)
        throw InputError(mFinalPath + ": cannot write: " + std::to_string(size) +
                         " bytes on disk of " + std::to_string(*writtenBytes) +
                         " written (disk full?)");
    mBytes = size;
    mFinished = true;
}

void AtomicOutput::commit() {
    // A signal that arrived while the file was written (a stage that does not poll) still
    // leaves no output: the destructor removes the temporary file.
    checkInterrupt(mInterrupter);
    finish();
    // The target is checked again: it may have become a device or a directory meanwhile.
    checkWritable(mFinalPath);
    place();
}

void AtomicOutput::place() {
    if (std::rename(mTempPath.c_str(), mFinalPath.c_str()) != 0) {
        const int err = errno;
        ::unlink(mTempPath.c_str());
        throw InputError(mFinalPath + ": cannot write: " + errnoText(err));
    }
    mCommitted = true;
    unregisterPending(mSlot);
    mSlot = -1;
    // The rename is durable only once the directory is on disk.
    fs::path dir = fs::path(mFinalPath).parent_path();
    if (dir.empty()) dir = ".";
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);  // the file is in place; a failure here cannot be undone or reported usefully
        ::close(dfd);
    }
}

AtomicOutput& OutputGroup::add(const std::string& path) {
    mOutputs.push_back(std::make_unique<AtomicOutput>(path, mInterrupter));
    return *mOutputs.back();
}

const AtomicOutput* OutputGroup::find(const std::string& finalPath) const {
    for (const auto& o : mOutputs)
        if (o->finalPath() == finalPath) return o.get();
    return nullptr;
}

void OutputGroup::commit() {
    checkInterrupt(mInterrupter);
    for (auto& o : mOutputs) o->finish();
    for (auto& o : mOutputs)
        checkWritable(o->finalPath());  // may have become a directory meanwhile
    // The point of no return: a few renames, not stopped by an interrupt between them.
    for (auto& o : mOutputs) {
        o->place();
        if (mOnPlaced) mOnPlaced(o->finalPath());
    }
}

void writeFileAtomic(const std::string& path, std::string_view contents,
                     const Interrupter* interrupter, OutputGroup* group) {
    writeOutput(path, interrupter, group, [&](AtomicOutput& out) {
        const int fd = ::open(out.tempPath().c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
        if (fd < 0) throw InputError(path + ": cannot write: " + errnoText(errno));
        try {
            writeAll(fd, contents.data(), contents.size(), path);
        } catch (...) {
            ::close(fd);
            throw;
        }
        if (::close(fd) != 0) throw InputError(path + ": cannot write: " + errnoText(errno));
        out.finish(contents.size());
    });
}

}  // namespace vdb_bake
