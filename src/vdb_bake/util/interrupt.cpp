#include "vdb_bake/util/interrupt.h"

#include <string>

namespace vdb_bake {

namespace {

std::string signalName(int sig) {
    switch (sig) {
        case SIGINT:
            return "SIGINT";
        case SIGTERM:
            return "SIGTERM";
        default:
            return "signal " + std::to_string(sig);
    }
}

}  // namespace

Interrupted::Interrupted(int signalNumber)
    : Error("interrupted by " + signalName(signalNumber)), mSignal(signalNumber) {}

void Interrupter::throwInterrupted() const {
    throw Interrupted(signalNumber());
}

}  // namespace vdb_bake
