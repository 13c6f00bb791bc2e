// Cancelling a running job: an Interrupter object passed into the library's long loops.
//
// Like OpenVDB's interrupter, the library never reads a signal or a global flag: a caller that
// wants to stop a job (a GUI's cancel button, a Python KeyboardInterrupt, a farm shard's
// SIGTERM) calls interrupt() on the Interrupter it handed to the job, from any thread or from a
// signal handler (interrupt() is one lock-free atomic compare-exchange, async-signal-safe). The
// job's loops poll it (checkInterrupt(): one relaxed load per photon batch, pixel or voxel) and
// throw Interrupted, which unwinds like any other error: AtomicOutput destructors delete the
// temporary files, and AtomicOutput::commit() refuses to rename once its Interrupter fired, so an
// interrupted job never leaves an output file.
//
// The CLI's SIGINT/SIGTERM handlers and its watchdog (for stages that cannot poll) are in
// tools/vdb_bake/signals.h; the library installs no handler.
#pragma once

#include <atomic>
#include <csignal>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

/// Thrown by a job whose Interrupter fired.
class Interrupted : public Error {
public:
    /// @p signalNumber is the reason given to Interrupter::interrupt() (SIGINT by default).
    explicit Interrupted(int signalNumber);
    int signalNumber() const { return mSignal; }
    /// Conventional exit status of a command stopped by the signal: 128 + signal number.
    int exitCode() const { return 128 + mSignal; }

private:
    int mSignal;
};

class Interrupter {
public:
    /// Asks every job holding this object to stop; @p signalNumber is what Interrupted reports
    /// ("interrupted by SIGTERM", exit code 143). The first call wins. Async-signal-safe.
    void interrupt(int signalNumber = SIGINT) noexcept {
        int none = 0;
        mSignal.compare_exchange_strong(none, signalNumber > 0 ? signalNumber : SIGINT,
                                        std::memory_order_relaxed);
    }
    bool interrupted() const noexcept { return mSignal.load(std::memory_order_relaxed) != 0; }
    /// The reason given to interrupt(), 0 if none.
    int signalNumber() const noexcept { return mSignal.load(std::memory_order_relaxed); }
    /// Throws Interrupted when interrupt() was called.
    void check() const {
        if (interrupted()) throwInterrupted();
    }
    /// Forgets an interrupt, so the object can serve the next job.
    void reset() noexcept { mSignal.store(0, std::memory_order_relaxed); }

private:
    [[noreturn]] void throwInterrupted() const;
    std::atomic<int> mSignal{0};
    static_assert(std::atomic<int>::is_always_lock_free, "interrupt() must be signal-safe");
};

/// Throws Interrupted when @p interrupter is given and fired. Cheap: poll it per photon batch,
/// pixel or voxel.
inline void checkInterrupt(const Interrupter* interrupter) {
    if (interrupter) interrupter->check();
}

}  // namespace vdb_bake
