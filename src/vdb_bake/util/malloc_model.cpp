#include "vdb_bake/util/malloc_model.h"

#include <cmath>

#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {

namespace {

// A request that no free memory of its arena can hold is mapped on its own, and unmapped when
// freed, when it is at least glibc's mmap threshold; a free top of an arena above the trim
// threshold is returned. Both are pinned while a job runs (pinMallocThresholds, called by every
// estimate before the job allocates): left to glibc the mmap threshold rises to the size of
// each mapped block freed, so where a 16-32 MiB block went depended on the threads' timing.
constexpr double kMmapThreshold = double(kPinnedMmapThreshold);
constexpr double kTrimThreshold = double(kPinnedTrimThreshold);
// Blocks below this fit the holes freed memory leaves between blocks still in use.
constexpr double kSmallBlock = 1.0 * 1048576.0;

}  // namespace

double mallocChunkBytes(double n) {
    return std::max(32.0, std::ceil((n + 8.0) / 16.0) * 16.0);
}

MallocReplay::Block MallocReplay::alloc(Arena a, double bytes, double count) {
    Block b;
    b.arena = a;
    b.count = count;
    if (bytes <= 0.0) return b;
    const double block = bytes / std::max(count, 1.0);
    double left = bytes;
    // Which free space glibc picks depends on the layout: the never-touched part is taken
    // first, the placement that faults in the most pages.
    if (block < kSmallBlock || block <= mUntouched[a] + mFree[a][kOpen]) take(mUntouched[a], left);
    if (block < kSmallBlock) take(mFree[a][kHoles], left);
    if (block <= mFree[a][kOpen]) take(mFree[a][kOpen], left);
    if (left > 0.0 && block >= kMmapThreshold) b.mapped = left;
    b.inArena = bytes - b.mapped;
    mUsed[a] += b.inArena;
    mMapped += b.mapped;
    mPeak = std::max(mPeak, resident());
    return b;
}

void MallocReplay::release(const Block& b, Freed how) {
    mUsed[b.arena] -= b.inArena;
    mMapped -= b.mapped;
    if (how == kTop && b.inArena + b.untouched > trimThreshold()) return;
    mFree[b.arena][how == kHoles ? kHoles : kOpen] += b.inArena;
    mUntouched[b.arena] += b.untouched;
}

MallocReplay::Block MallocReplay::reserve(Arena a, double touched, double reserved, double count) {
    if (reserved / std::max(count, 1.0) >= kMmapThreshold) {
        Block b;
        b.arena = a;
        b.count = count;
        b.mapped = touched;
        mMapped += touched;
        mPeak = std::max(mPeak, resident());
        return b;
    }
    Block b = alloc(a, touched, count);
    b.untouched = std::max(0.0, reserved - touched);
    return b;
}

std::pair<MallocReplay::Block, MallocReplay::Block> MallocReplay::allocSplit(int threads,
                                                                             double bytes,
                                                                             double count) {
    const double w = workerShare(threads, count);
    return {alloc(kMain, bytes * (1.0 - w), count * (1.0 - w)),
            alloc(kWorkers, bytes * w, count * w)};
}

MallocReplay::Block MallocReplay::grow(Arena a, double n, double elementBytes, double count,
                                       double threads) {
    Block prev;
    if (n < 1.0 || count <= 0.0) return prev;
    const double live = std::min(count, std::max(threads, 1.0));
    double cap = 1.0;
    for (;; cap *= 2.0) {
        const Block b = alloc(a, mallocChunkBytes(cap * elementBytes) * live, live);
        release(prev, kOpen);
        prev = b;
        if (cap >= n) break;
    }
    const Block later =
        alloc(a, mallocChunkBytes(cap * elementBytes) * (count - live), count - live);
    prev.inArena += later.inArena;
    prev.mapped += later.mapped;
    prev.count = count;
    return prev;
}

double MallocReplay::trimThreshold() const {
    return kTrimThreshold;
}

}  // namespace vdb_bake
