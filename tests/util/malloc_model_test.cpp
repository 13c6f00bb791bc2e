// The glibc malloc model the memory estimates replay: chunk rounding, mapped blocks returned when
// freed, freed arena memory kept and reused by the blocks glibc would place there, a free top
// above the trim threshold returned, never-touched reserved space faulted in by later blocks, and
// the worst split of the work between threads. Sizes in MiB where the rule is about big blocks.
#include "vdb_bake/util/malloc_model.h"

#include <iterator>

#include <gtest/gtest.h>

#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {
namespace {

constexpr double kMiB = 1048576.0;

TEST(MallocModel, ChunkHasHeaderGranulesAndMinimum) {
    EXPECT_EQ(mallocChunkBytes(0.0), 32.0);
    EXPECT_EQ(mallocChunkBytes(24.0), 32.0);
    EXPECT_EQ(mallocChunkBytes(25.0), 48.0);
    EXPECT_EQ(mallocChunkBytes(1000.0), 1008.0);
}

TEST(MallocModel, MappedBlocksAreReturnedWhenFreed) {
    MallocReplay r;
    const double big = double(kPinnedMmapThreshold) + kMiB;
    r.release(r.alloc(MallocReplay::kMain, big), MallocReplay::kHoles);
    r.alloc(MallocReplay::kMain, big);
    EXPECT_EQ(r.peak(), big);  // the second is mapped anew, the first gone
}

TEST(MallocModel, FreedArenaMemoryIsReusedOnlyWhereGlibcWouldPlaceTheBlock) {
    {  // small blocks fill the holes between blocks still in use
        MallocReplay r;
        r.release(r.alloc(MallocReplay::kMain, 100 * 1000.0, 100), MallocReplay::kHoles);
        r.alloc(MallocReplay::kMain, 100 * 1000.0, 100);
        EXPECT_EQ(r.peak(), 100 * 1000.0);
    }
    {  // a large block does not fit a hole
        MallocReplay r;
        r.release(r.alloc(MallocReplay::kMain, 2 * kMiB), MallocReplay::kHoles);
        r.alloc(MallocReplay::kMain, 2 * kMiB);
        EXPECT_EQ(r.peak(), 4 * kMiB);
    }
    {  // but it fits the open space a stage left by freeing all it allocated
        MallocReplay r;
        r.release(r.alloc(MallocReplay::kMain, 2 * kMiB), MallocReplay::kOpen);
        r.alloc(MallocReplay::kMain, 2 * kMiB);
        EXPECT_EQ(r.peak(), 2 * kMiB);
    }
    {  // each arena reuses only its own freed memory
        MallocReplay r;
        r.release(r.alloc(MallocReplay::kMain, 2 * kMiB), MallocReplay::kOpen);
        r.alloc(MallocReplay::kWorkers, 2 * kMiB);
        EXPECT_EQ(r.peak(), 4 * kMiB);
    }
}

TEST(MallocModel, FreeTopAboveTrimThresholdIsReturned) {
    const double top = 40 * kMiB;  // in 1 MiB blocks: none is mapped
    ASSERT_GT(top, double(kPinnedTrimThreshold));
    MallocReplay r;
    r.release(r.alloc(MallocReplay::kMain, top, 40), MallocReplay::kTop);
    r.alloc(MallocReplay::kMain, 2 * kMiB);
    EXPECT_EQ(r.peak(), top);  // nothing of the top stayed: the new block grows the arena
    MallocReplay kept;
    kept.release(kept.alloc(MallocReplay::kMain, 20 * kMiB, 20), MallocReplay::kTop);
    kept.alloc(MallocReplay::kMain, 2 * kMiB);
    EXPECT_EQ(kept.peak(), 20 * kMiB);  // below the threshold the top stays and is reused
}

TEST(MallocModel, UntouchedReservedSpaceIsFaultedInByLaterBlocks) {
    MallocReplay r;
    // A buffer reserved for 8 MiB, 1 MiB written: only that is resident.
    const MallocReplay::Block b = r.reserve(MallocReplay::kMain, 1 * kMiB, 8 * kMiB);
    EXPECT_EQ(r.peak(), 1 * kMiB);
    r.release(b, MallocReplay::kOpen);
    // A 4 MiB block placed in the never-touched part: 4 MiB more resident, the freed MiB kept.
    r.alloc(MallocReplay::kMain, 4 * kMiB);
    EXPECT_EQ(r.peak(), 5 * kMiB);
}

TEST(MallocModel, WorstOverSplitsTakesTheHighestPeak) {
    int runs = 0;
    // Two threads: the workers' share goes to their arena, where the main arena's freed space
    // cannot hold it; the worst split puts all of it there.
    const double peak = worstOverSplits([&](MallocReplay& r) {
        ++runs;
        r.release(r.alloc(MallocReplay::kMain, 8 * kMiB, 8), MallocReplay::kOpen);
        r.allocSplit(2, 8 * kMiB, 8);
    });
    EXPECT_EQ(runs, int(std::size(kWorkerSplits) * std::size(kWorkerSplits)));
    EXPECT_EQ(peak, 16 * kMiB);
}

}  // namespace
}  // namespace vdb_bake
