// The CLI's SIGINT/SIGTERM handling, on top of the library's Interrupter (util/interrupt.h).
//
// A farm scheduler or a user stops a run with SIGTERM or Ctrl-C. The handler only calls
// Interrupter::interrupt() on the CLI's interrupter (async-signal-safe) and wakes the watchdog;
// the job's loops see it and unwind, and the CLI exits with 128 + signal number (130 for SIGINT,
// 143 for SIGTERM), as a shell reports a killed command.
//
// Stages that cannot poll (scene import, the Embree BVH build, an OpenVDB or OIIO write, a read
// blocked on a slow file system) are covered by a watchdog thread (startInterruptWatchdog): when
// the run has not ended within the grace period after the signal, it deletes every temporary
// output file still registered (util/atomic_file.h), prints the same message and exits with
// 128 + signal itself. So a run always stops within the grace period and leaves no file.
//
// A second signal (SIGINT or SIGTERM) does not wait: the handler deletes the temporary output
// files (util/atomic_file.h, async-signal-safe) and exits with 128 + signal at once.
//
// The CLI installs the handlers before main() (a constructor in main.cpp), so a signal that
// arrives while the flags are parsed ends the same way as one during the job.
#pragma once

#include "vdb_bake/util/interrupt.h"

namespace vdb_bake::cli {

/// Installs the SIGINT and SIGTERM handlers, which interrupt @p target (idempotent; the last
/// target wins).
void installInterruptHandlers(Interrupter& target);

/// Starts the watchdog thread described above (idempotent). @p cleanup runs on the watchdog
/// thread before the forced exit.
void startInterruptWatchdog(double graceSeconds, void (*cleanup)());

/// Decides who reports an interrupt and exits: the main thread (after unwinding) or the
/// watchdog. Returns true exactly once per process; a caller that gets false must not exit on its
/// own because the watchdog is already doing so.
bool claimInterruptExit();

}  // namespace vdb_bake::cli
