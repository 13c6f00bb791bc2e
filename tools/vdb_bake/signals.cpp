#include "signals.h"

#include "vdb_bake/util/atomic_file.h"

#include <semaphore.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace vdb_bake::cli {

namespace {

// The interrupter the handler fires; a lock-free atomic pointer is safe to load in a handler.
std::atomic<Interrupter*> gTarget{nullptr};
static_assert(std::atomic<Interrupter*>::is_always_lock_free, "handler state must be lock-free");

// The watchdog sleeps on a POSIX semaphore: sem_post is async-signal-safe (POSIX 2.4.3).
sem_t gWatchdogWake;
std::atomic<bool> gWatchdogStarted{false};
std::atomic<bool> gExitClaimed{false};

// Signals received so far (SIGINT and SIGTERM together).
std::atomic<int> gSignals{0};

// The line for a second signal, written with write(2) only (no allocation in a handler).
void writeInterruptedLine(int sig) {
    const char* line = sig == SIGTERM ? "vdb_bake: interrupted by SIGTERM\n"
                                      : "vdb_bake: interrupted by SIGINT\n";
    [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, line, std::strlen(line));
}

extern "C" void onInterruptSignal(int sig) {
    if (gSignals.fetch_add(1, std::memory_order_relaxed) > 0) {
        // A second signal: the user does not want to wait for the unwinding. Stop at once, but
        // take the temporary files along (the registry is async-signal-safe).
        removePendingTempFiles();
        if (claimInterruptExit()) writeInterruptedLine(sig);
        ::_exit(128 + sig);
    }
    if (Interrupter* t = gTarget.load(std::memory_order_relaxed)) t->interrupt(sig);
    if (gWatchdogStarted.load(std::memory_order_relaxed)) ::sem_post(&gWatchdogWake);
}

void install(int sig) {
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = onInterruptSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    ::sigaction(sig, &sa, nullptr);
}

}  // namespace

void installInterruptHandlers(Interrupter& target) {
    gTarget.store(&target, std::memory_order_relaxed);
    install(SIGINT);
    install(SIGTERM);
}

void startInterruptWatchdog(double graceSeconds, void (*cleanup)()) {
    static std::once_flag once;
    std::call_once(once, [graceSeconds, cleanup] {
        if (::sem_init(&gWatchdogWake, 0, 0) != 0) return;  // no watchdog; polling still works
        std::thread([graceSeconds, cleanup] {
            while (::sem_wait(&gWatchdogWake) != 0) {
            }  // EINTR: the signal itself may interrupt the wait
            std::this_thread::sleep_for(std::chrono::duration<double>(graceSeconds));
            // Still running: a stage that does not poll. Exit now, unless the main thread is
            // already reporting the interrupt.
            if (!claimInterruptExit()) return;
            if (cleanup) cleanup();
            const Interrupter* t = gTarget.load(std::memory_order_relaxed);
            const int sig = t && t->signalNumber() ? t->signalNumber() : SIGTERM;
            const std::string line = std::string("vdb_bake: ") + Interrupted(sig).what() + "\n";
            [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
            ::_exit(128 + sig);
        }).detach();
        gWatchdogStarted.store(true, std::memory_order_relaxed);
        const Interrupter* t = gTarget.load(std::memory_order_relaxed);
        if (t && t->interrupted()) ::sem_post(&gWatchdogWake);  // arrived before the store
    });
}

bool claimInterruptExit() {
    bool expected = false;
    return gExitClaimed.compare_exchange_strong(expected, true);
}

}  // namespace vdb_bake::cli
