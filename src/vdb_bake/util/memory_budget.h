// The `--memory-limit` budget: parsing sizes such as 512M, 4G or 1.5G, printing byte counts,
// and refusing a run whose estimated peak memory exceeds the limit before it allocates.
//
// The estimate itself is made by the stage that knows the data (pipeline/memory_estimate.h); this
// file only knows bytes. Units are binary: K = 2^10, M = 2^20, G = 2^30, T = 2^40 bytes.
#pragma once

#include <cstdint>
#include <string>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

/// The run would exceed a resource limit the user set (exit code 1).
class BudgetError : public Error {
public:
    using Error::Error;
};

/// Parses a size: a positive decimal number with an optional K, M, G or T suffix (binary, case
/// insensitive, optionally followed by B or iB), or plain bytes. Throws UsageError naming
/// @p flag for anything else (empty, negative, zero, non-finite, unknown suffix, > 2^60 bytes).
uint64_t parseByteSize(const std::string& text, const std::string& flag);

/// The machine's physical memory (sysconf), bytes; 0 when unknown.
uint64_t physicalMemoryBytes();

/// "1.5 GiB", "512 MiB", "300 KiB", "17 B".
std::string formatBytes(uint64_t bytes);

/// glibc malloc's thresholds while a job runs (pinMallocThresholds): a request of at least
/// kPinnedMmapThreshold bytes that no freed memory holds is mapped on its own and unmapped when
/// freed; a free top of an arena above kPinnedTrimThreshold is returned to the system.
inline constexpr uint64_t kPinnedMmapThreshold = uint64_t(16) << 20;
inline constexpr uint64_t kPinnedTrimThreshold = uint64_t(32) << 20;

/// Fixes glibc's mmap and trim thresholds at kPinnedMmapThreshold / kPinnedTrimThreshold for
/// the rest of the process (mallopt; nothing on other C libraries). Left to itself glibc raises
/// the mmap threshold to the size of each mapped block freed (up to 32 MiB), so whether a block
/// of 16-32 MiB (an accumulator, a sort buffer) is mapped and returned when freed, or kept in
/// an arena, depends on which threads freed what first: the peak moved by ~30 MiB from run to
/// run under load. Pinned, the rule the memory estimate replays holds whatever the
/// thread timing. It changes where memory comes from, never a computed value.
void pinMallocThresholds();

/// Throws BudgetError when @p estimateBytes > @p limitBytes (limit 0 = no limit), naming
/// @p flag, both numbers and @p what (the breakdown, e.g. "cache ~4.0 GiB for ~30M voxels").
void checkMemoryBudget(uint64_t estimateBytes, uint64_t limitBytes, const std::string& what,
                       const std::string& flag = VDB_OPT("memory_limit"));

}  // namespace vdb_bake
