// Clean interruption by SIGINT/SIGTERM.
//
// A farm scheduler or a user stops a run with SIGTERM or Ctrl-C. The handler only records the
// signal (async-signal-safe: one lock-free atomic store); long loops poll it through
// throwIfInterrupted(), which throws Interrupted. The exception unwinds like any other error, so
// AtomicOutput destructors delete temporary files, and AtomicOutput::commit() refuses to rename
// once a signal arrived, so an interrupted run never leaves an output file. The CLI exits with
// 128 + signal number (130 for SIGINT, 143 for SIGTERM), as a shell reports a killed command.
//
// Stages that cannot poll (scene import, the Embree BVH build, an OpenVDB or OIIO write, a read
// blocked on a slow file system) are covered by a watchdog thread (startInterruptWatchdog): when
// the run has not ended within the grace period after the signal, it deletes every temporary
// output file still registered (util/atomic_file.h), prints the same message and exits with
// 128 + signal itself. So a run always stops within the grace period and leaves no file.
//
// The handler is installed with SA_RESETHAND: a second identical signal takes the default action
// (immediate termination).
#pragma once

#include "vdb_bake/util/error.h"

namespace vdb_bake {

/// Thrown by throwIfInterrupted() after SIGINT or SIGTERM.
class Interrupted : public Error {
public:
    explicit Interrupted(int signalNumber);
    int signalNumber() const { return mSignal; }
    /// Conventional exit status of a command stopped by the signal: 128 + signal number.
    int exitCode() const { return 128 + mSignal; }

private:
    int mSignal;
};

/// Installs the SIGINT and SIGTERM handlers (idempotent).
void installInterruptHandlers();

/// Starts the watchdog thread described above (idempotent; the CLI calls it, tests of the library
/// do not). @p cleanup runs on the watchdog thread before the forced exit.
void startInterruptWatchdog(double graceSeconds, void (*cleanup)());

/// Decides who reports an interrupt and exits: the main thread (after unwinding) or the
/// watchdog. Returns true exactly once per process; a caller that gets false must not exit on its
/// own because the watchdog is already doing so.
bool claimInterruptExit();

/// Signal number received since installation, 0 if none.
int interruptSignal();

/// Throws Interrupted if a signal arrived. Cheap (one relaxed atomic load): poll it per photon
/// batch, pixel or triangle chunk.
inline void throwIfInterrupted();

/// Forgets a received signal and reinstalls the handlers. For tests.
void resetInterruptForTesting();

namespace detail {
[[noreturn]] void throwInterrupted(int signalNumber);
bool interruptPending();
}  // namespace detail

inline void throwIfInterrupted() {
    if (detail::interruptPending()) detail::throwInterrupted(interruptSignal());
}

}  // namespace vdb_bake
