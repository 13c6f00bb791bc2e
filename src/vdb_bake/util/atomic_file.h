// Atomic output files.
//
// Every output vdb_bake writes goes first to a temporary file in the target directory and is
// renamed into place only when complete, so a failed or interrupted run never leaves a partial
// file under the requested name.
#pragma once

#include <string>

#include "vdb_bake/util/interrupt.h"

namespace vdb_bake {

class AtomicOutput {
public:
    /// Prepares to write @p finalPath. Throws InputError when its directory does not exist or
    /// is not writable, so the caller can fail before doing any work.
    /// commit() refuses to rename once @p interrupter (optional) fired.
    explicit AtomicOutput(std::string finalPath, const Interrupter* interrupter = nullptr);
    ~AtomicOutput();  ///< Removes the temporary file unless commit() succeeded.
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;

    /// The path to write the contents to.
    const std::string& tempPath() const { return mTempPath; }
    const std::string& finalPath() const { return mFinalPath; }
    /// Renames the temporary file onto the final path. Throws Interrupted (and keeps the final
    /// path untouched) when the interrupter given to the constructor fired (util/interrupt.h).
    void commit();

private:
    std::string mFinalPath;
    std::string mTempPath;
    const Interrupter* mInterrupter;
    bool mCommitted = false;
};

/// Deletes the temporary file of every AtomicOutput that is neither committed nor destroyed. For
/// the CLI's interrupt watchdog (tools/vdb_bake/signals.h), which exits without unwinding.
void removePendingTempFiles();

/// Writes @p contents to @p path atomically. Throws InputError on failure.
void writeFileAtomic(const std::string& path, const std::string& contents,
                     const Interrupter* interrupter = nullptr);

/// Throws InputError naming @p path when it cannot be created (missing directory, no
/// permission, or it names a directory).
void checkWritable(const std::string& path);

/// True when @p a and @p b name the same file (the same inode if both exist, else the same
/// canonical path), so an output would overwrite an input.
bool samePath(const std::string& a, const std::string& b);

/// Throws UsageError "@p flag: @p output is also @p what" when @p output names the same file as
/// @p input (empty paths are ignored).
void checkNotOverwriting(const std::string& output, const std::string& flag,
                         const std::string& input, const std::string& what);

}  // namespace vdb_bake
