// The progress callback of long library calls (voxelize, photon pass, render). Kept apart from
// util/progress.h (the terminal reporting) so that pipeline headers stay light.
#pragma once

#include <cstdint>
#include <functional>

namespace vdb_bake {

/// @p done of @p total work units so far. May be called from any thread.
using ProgressFn = std::function<void(uint64_t done, uint64_t total)>;

}  // namespace vdb_bake
