#include "vdb_bake/util/interrupt.h"

#include <semaphore.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>

namespace vdb_bake {

namespace {

// A lock-free atomic is async-signal-safe to store from a handler (C++17 [support.signal]).
std::atomic<int> gSignal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal flag must be lock-free");

// The watchdog sleeps on a POSIX semaphore: sem_post is async-signal-safe (POSIX 2.4.3).
sem_t gWatchdogWake;
std::atomic<bool> gWatchdogStarted{false};
std::atomic<bool> gExitClaimed{false};

extern "C" void onInterruptSignal(int sig) {
    int none = 0;
    gSignal.compare_exchange_strong(none, sig, std::memory_order_relaxed);
    if (gWatchdogStarted.load(std::memory_order_relaxed)) ::sem_post(&gWatchdogWake);
}

void install(int sig) {
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = onInterruptSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART | SA_RESETHAND;
    ::sigaction(sig, &sa, nullptr);
}

std::string signalName(int sig) {
    switch (sig) {
        case SIGINT: return "SIGINT";
        case SIGTERM: return "SIGTERM";
        default: return "signal " + std::to_string(sig);
    }
}

}  // namespace

Interrupted::Interrupted(int signalNumber)
    : Error("interrupted by " + signalName(signalNumber)),
      mSignal(signalNumber) {}

void installInterruptHandlers() {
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
            const int sig = gSignal.load(std::memory_order_relaxed);
            const std::string line = std::string("vdb_bake: ") + Interrupted(sig).what() + "\n";
            [[maybe_unused]] ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
            ::_exit(128 + sig);
        }).detach();
        gWatchdogStarted.store(true, std::memory_order_relaxed);
        if (interruptSignal() != 0) ::sem_post(&gWatchdogWake);  // arrived before the store
    });
}

bool claimInterruptExit() {
    bool expected = false;
    return gExitClaimed.compare_exchange_strong(expected, true);
}

int interruptSignal() { return gSignal.load(std::memory_order_relaxed); }

void resetInterruptForTesting() {
    gSignal.store(0, std::memory_order_relaxed);
    installInterruptHandlers();
}

namespace detail {
bool interruptPending() { return gSignal.load(std::memory_order_relaxed) != 0; }
[[noreturn]] void throwInterrupted(int signalNumber) { throw Interrupted(signalNumber); }
}  // namespace detail

}  // namespace vdb_bake
