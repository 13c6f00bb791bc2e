// A model of how glibc malloc grows a process's resident memory, for the peak-memory estimates
// (pipeline/memory_estimate.h): a stage's allocations and frees are replayed in its order, and
// the replay's peak is the estimate.
//
// Pipeline position: a utility below everything; it knows bytes, arenas and glibc's thresholds,
// nothing of the stages. pipeline/memory_estimate.cpp replays each job's allocations on it, with
// counts predicted from the scene (voxelize/voxel_prediction.h) and the sizes of the stages' own
// records (exported by their headers).
//
// The rule it models, glibc with its thresholds pinned (pinMallocThresholds, util/memory_budget.h;
// every estimate pins them first): a request that no freed memory of its arena holds is mapped on
// its own when it is at least kPinnedMmapThreshold (16 MiB) and returned when freed; smaller ones
// grow the arena of the allocating thread (the main thread's or a worker's, the workers' lumped
// together), whose freed memory stays resident; small blocks (tree nodes, per-voxel vectors)
// reuse it, larger arrays only when a stage freed everything it allocated (no block that stays
// was allocated among it). What depends on the thread timing (which thread allocates which
// share of a stage's work) is taken at its worst: worstOverSplits runs the replay for a grid of
// splits and keeps the highest peak. Freed space that was reserved but never written (a
// std::vector reserved ahead and filled part way) is not resident, and later blocks are placed
// there first, faulting their pages in.
#pragma once

#include <algorithm>
#include <utility>

namespace vdb_bake {

/// Bytes malloc takes for a request of @p n bytes: an 8-byte header, 16-byte granules, 32 at
/// least.
double mallocChunkBytes(double n);

/// The memory a replay holds: per arena (the main thread's, and the worker threads' lumped
/// together) the bytes in use and the freed bytes it keeps, plus the mapped blocks. Freed memory
/// is kept as holes when blocks that stay in use were allocated among it (only small blocks
/// reuse holes), or as open space when a stage frees all it allocated (any block that fits
/// reuses it). A block reserved larger than it is filled (reserve) leaves, when freed, free
/// space whose pages were never touched: not resident, but where later blocks may be placed,
/// faulting their pages in (the photon pass's pending-hit buffers, reserved for
/// kPendingHits, photons/photon_tracer.h, held the MIP levels' leaf tables and the write's
/// buffers, ~6 MiB the replay had counted as reusing resident memory). Bytes are doubles: the
/// counts replayed are predictions, not integers.
class MallocReplay {
public:
    enum Arena { kMain = 0, kWorkers = 1 };
    enum Freed { kHoles = 0, kOpen = 1, kTop = 2 };
    struct Block {
        Arena arena = kMain;
        double inArena = 0.0, mapped = 0.0, count = 0.0;
        double untouched = 0.0;  // reserved beyond inArena, never touched (reserve)
    };

    /// @p count blocks of @p bytes / @p count bytes each.
    Block alloc(Arena a, double bytes, double count = 1.0);
    /// kTop: the last blocks of their arena, freed in a run; glibc returns a free top of more
    /// than its trim threshold to the system.
    void release(const Block& b, Freed how);
    /// @p count blocks reserved for @p reserved bytes together, of which only the first
    /// @p touched are written (a std::vector reserved ahead and filled part way). Only the
    /// touched pages are resident; a reservation mapped on its own (at least the mmap
    /// threshold) leaves nothing when freed, one carved from the arena leaves the rest as
    /// untouched free space (see the class comment).
    Block reserve(Arena a, double touched, double reserved, double count = 1.0);
    /// Work split over @p threads threads: the main thread's share of @p bytes in @p count
    /// blocks in its arena, the rest in the workers'.
    std::pair<Block, Block> allocSplit(int threads, double bytes, double count);
    void release(const std::pair<Block, Block>& b, Freed how) {
        release(b.first, how);
        release(b.second, how);
    }
    /// @p count std::vectors of @p n elements of @p elementBytes grown by push_back (capacity
    /// doubling from 1), filled by @p threads threads at a time; returns the final buffers. A
    /// vector frees each outgrown buffer next to the one before it, so together they leave one
    /// open region below its final buffer; the vectors a thread fills later reuse it.
    Block grow(Arena a, double n, double elementBytes, double count = 1.0, double threads = 1.0);
    /// Free memory at the top of an arena beyond this is returned to the system (glibc's
    /// M_TRIM_THRESHOLD).
    double trimThreshold() const;
    /// The share of @p units units of work split over @p threads threads that the worker
    /// threads take (their allocations go to their arenas, the rest to the main thread's).
    /// Which thread takes which unit depends on the timing (a loaded machine lets one thread
    /// take most): the replay is run for every split in kWorkerSplits and the highest peak
    /// counts (worstOverSplits). Split < 0: the even split, (threads - 1) / threads.
    double workerShare(int threads, double units) const { return share(mSplit, threads, units); }
    /// The same for the photon batches the threads trace (which thread's pending-hit buffer
    /// fills how far): timing of another stage, so a split of its own.
    double traceShare(int threads, double units) const {
        return share(mTraceSplit, threads, units);
    }
    void setSplit(double split, double traceSplit) {
        mSplit = split;
        mTraceSplit = traceSplit;
    }
    /// The end of the process: what stays resident is counted at the peak so far. glibc gives
    /// arena memory back only by trimming a free top, so which of the stages' freed blocks are
    /// still resident at the end depends on their layout, which the replay does not know; the
    /// RSS at the end is at most the peak before it, whatever the layout. (A bake with MIP
    /// levels can end ~6 MiB above its replay: the pending-hit buffers' untouched pages, see
    /// reserve.)
    void unmapAll() {
        mMapped = 0.0;
        mExitArenas = mPeak - mPages;
    }
    /// Pages the process touches that malloc does not count (code).
    void addPages(double bytes) {
        mPages += bytes;
        mPeak = std::max(mPeak, resident());
    }
    double peak() const { return mPeak; }

private:
    static double share(double split, int threads, double units) {
        if (threads <= 1 || units <= 1.0) return 0.0;
        return split >= 0.0 ? split : double(threads - 1) / double(threads);
    }
    static void take(double& from, double& left) {
        const double t = std::min(from, left);
        from -= t;
        left -= t;
    }
    double arenas() const {
        return mUsed[0] + mUsed[1] + mFree[0][0] + mFree[0][1] + mFree[1][0] + mFree[1][1];
    }
    double resident() const { return std::max(arenas(), mExitArenas) + mMapped + mPages; }
    double mUsed[2] = {0.0, 0.0};
    double mFree[2][2] = {{0.0, 0.0}, {0.0, 0.0}};
    double mUntouched[2] = {0.0, 0.0};  // free space never touched, per arena
    double mMapped = 0.0, mPages = 0.0, mPeak = 0.0;
    double mSplit = -1.0, mTraceSplit = -1.0;
    double mExitArenas = 0.0;
};

/// The worker share of the work a replay splits: the even split, all on the main thread, all on
/// the workers, and steps of 1/8 between. The peak is piecewise linear in the share (each
/// arena's bytes are linear in it, and the reuse of freed memory is a min of them); between two
/// points of the grid it exceeds both only where an arena's freed memory runs out, by at most
/// the bytes 1/8 of the split work allocates.
inline constexpr double kWorkerSplits[] = {-1.0, 0.0,   0.125, 0.25,  0.375,
                                           0.5,  0.625, 0.75,  0.875, 1.0};

/// The highest peak of @p replay (filling a MallocReplay) over the splits of kWorkerSplits, for
/// the stages' work and, independently, the photon batches (MallocReplay::traceShare).
template <typename Fn>
double worstOverSplits(Fn&& replay) {
    double peak = 0.0;
    for (double split : kWorkerSplits)
        for (double traceSplit : kWorkerSplits) {
            MallocReplay r;
            r.setSplit(split, traceSplit);
            replay(r);
            peak = std::max(peak, r.peak());
        }
    return peak;
}

}  // namespace vdb_bake
