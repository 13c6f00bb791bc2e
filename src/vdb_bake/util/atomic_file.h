// Atomic, durable output files.
//
// Every output vdb_bake writes goes first to a temporary file in the target directory and is
// renamed into place only when complete, so a failed or interrupted run never leaves a partial
// file under the requested name. "Complete" is checked, not assumed: the writer says how many
// bytes it wrote, finish() compares that with the file's size on disk and fsyncs it (a full disk
// shows up there when the writer's own error checks missed it), and commit() fsyncs the
// directory after the rename, so the new name survives a crash.
//
// A job with several outputs (a cache, its --stats file, a photon dump) writes all of them
// through one OutputGroup and commits them together at the end: a failure in a later write
// leaves none of the earlier outputs behind.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

class AtomicOutput {
public:
    /// Prepares to write @p finalPath: creates an empty temporary file next to it. Throws
    /// InputError when its directory does not exist or is not writable, or when @p finalPath
    /// exists and is not a regular file (a device such as /dev/full, a FIFO, a socket: a rename
    /// would replace the device node instead of writing to it), so the caller fails before
    /// doing any work. commit() refuses to rename once @p interrupter (optional) fired.
    explicit AtomicOutput(std::string finalPath, const Interrupter* interrupter = nullptr);
    ~AtomicOutput();  ///< Removes the temporary file unless commit() succeeded.
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    /// The path to write the contents to.
    const std::string& tempPath() const { return mTempPath; }
    const std::string& finalPath() const { return mFinalPath; }
    /// The file's size, once finish() succeeded.
    uint64_t bytes() const { return mBytes; }

    /// Ends the write: throws InputError "FINAL: cannot write: ..." when the temporary file is
    /// empty, when its size is not @p writtenBytes (when given: what the writer wrote), or when
    /// fsync fails (ENOSPC, EIO). Idempotent after success.
    void finish(std::optional<uint64_t> writtenBytes = std::nullopt);
    /// finish() if not done, then renames the temporary file onto the final path and fsyncs the
    /// directory. Throws Interrupted (and keeps the final path untouched) when the interrupter
    /// given to the constructor fired (util/interrupt.h).
    void commit();

private:
    friend class OutputGroup;
    // The rename and the directory's fsync, no interrupt check (commit() and OutputGroup::commit).
    void place();

    std::string mFinalPath;
    std::string mTempPath;
    const Interrupter* mInterrupter;
    uint64_t mBytes = 0;
    int mSlot = -1;  ///< index in the signal-safe registry of pending temporary files
    bool mFinished = false;
    bool mCommitted = false;
};

/// The outputs of one job, committed together (see the top of this file). Writers given a group
/// write and finish() their file and leave the commit to the group.
class OutputGroup {
public:
    explicit OutputGroup(const Interrupter* interrupter = nullptr) : mInterrupter(interrupter) {}
    /// A new output for @p path, owned by the group until commit() or destruction.
    AtomicOutput& add(const std::string& path);
    /// finish()es every output, then renames each into place (in the order added). Throws
    /// Interrupted or InputError before any rename when one output cannot be finished. An
    /// interrupt during the renames does not stop them: the outputs are all placed or none is
    /// (a SIGINT between two renames would leave the .vdb without its --stats).
    void commit();
    /// Called with each output's final path right after its rename (a test's hook, or a log).
    void onPlaced(std::function<void(const std::string&)> fn) { mOnPlaced = std::move(fn); }
    bool empty() const { return mOutputs.empty(); }
    /// The output added for @p finalPath, or nullptr.
    const AtomicOutput* find(const std::string& finalPath) const;

private:
    const Interrupter* mInterrupter;
    std::vector<std::unique_ptr<AtomicOutput>> mOutputs;
    std::function<void(const std::string&)> mOnPlaced;
};

/// Runs @p write(AtomicOutput&) on an output for @p path. Without @p group the output is
/// committed when @p write returns; with one it is left to the group's commit(). @p write must
/// call finish() on it (with the byte count it wrote, when it knows it).
template <typename WriteFn>
void writeOutput(const std::string& path, const Interrupter* interrupter, OutputGroup* group,
                 WriteFn&& write) {
    if (group) {
        write(group->add(path));
        return;
    }
    AtomicOutput out(path, interrupter);
    write(out);
    out.commit();
}

/// When @p name (a file name in the directory of output @p finalName) is an AtomicOutput's
/// temporary file for that output, ".STEM.tmpPID-N.EXT", the PID of the process that made it.
/// @p maxName: the directory's longest file name (a shortened STEM is matched only in names of
/// that length).
std::optional<long> staleTempPid(const std::string& finalName, const std::string& name,
                                 size_t maxName);

/// Removes the temporary files of output @p finalPath (staleTempPid) whose process no longer
/// exists on this machine: what a run killed by SIGKILL (or a crash) left. The AtomicOutput
/// constructor calls it, so the next write of the same output cleans up. A temporary file of
/// a live process (or one whose PID was reused) is kept.
void removeStaleTempFiles(const std::string& finalPath);

/// Deletes the temporary file of every AtomicOutput that is neither committed nor destroyed.
/// Async-signal-safe (one unlink() per pending file, no locks, no allocation): for the CLI's
/// signal handler and interrupt watchdog (tools/vdb_bake/signals.h), which exit without
/// unwinding.
void removePendingTempFiles() noexcept;

/// Writes @p bytes to @p fd (a loop over write(2), retrying EINTR). Throws InputError
/// "@p name: cannot write: REASON" on any failure (ENOSPC, EIO, EFBIG...).
void writeAll(int fd, const void* bytes, size_t size, const std::string& name);

/// Writes @p contents to @p path atomically (see OutputGroup for @p group). Throws InputError
/// on failure.
void writeFileAtomic(const std::string& path, std::string_view contents,
                     const Interrupter* interrupter = nullptr, OutputGroup* group = nullptr);

/// Throws InputError naming @p path when it cannot be created (missing directory, no
/// permission, or it exists and is not a regular file), and UsageError naming @p flag (the
/// option that gave it, e.g. "--stats"; may be null) when it names a directory.
void checkWritable(const std::string& path, const char* flag = nullptr);

/// True when @p a and @p b name the same file: the same device and inode when both exist (so
/// symlinks and hard links too), else the same path once resolved (symlinks of the part that
/// exists followed, the rest lexically normalised, absolute), so an output would overwrite an
/// input or another output.
bool samePath(const std::string& a, const std::string& b);

/// Throws UsageError "@p flag: @p output is also @p what" when @p output names the same file as
/// @p input (empty paths are ignored).
void checkNotOverwriting(const std::string& output, const std::string& flag,
                         const std::string& input, const std::string& what);

}  // namespace vdb_bake
