#include "vdb_bake/util/interrupt.h"

#include <signal.h>

#include <atomic>
#include <cstring>
#include <string>

namespace vdb_bake {

namespace {

// A lock-free atomic is async-signal-safe to store from a handler (C++17 [support.signal]).
std::atomic<int> gSignal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal flag must be lock-free");

extern "C" void onInterruptSignal(int sig) {
    int none = 0;
    gSignal.compare_exchange_strong(none, sig, std::memory_order_relaxed);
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
