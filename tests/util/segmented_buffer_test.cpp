#include "vdb_bake/util/segmented_buffer.h"

#include <cstdint>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

namespace vdb_bake {
namespace {

// Segments of 64 bytes (8 values): appends that fill a segment exactly, straddle two and span
// several give back every value in order, in a vector of exactly their count.
TEST(SegmentedBuffer, ReleasesAppendsInOrderAcrossSegmentBoundaries) {
    using Buffer = SegmentedBuffer<uint64_t, 64>;
    static_assert(Buffer::kSegmentSize == 8);
    Buffer b;
    EXPECT_TRUE(b.empty());
    std::vector<uint64_t> expected;
    uint64_t next = 0;
    for (size_t n : {size_t(8), size_t(3), size_t(0), size_t(7), size_t(29), size_t(1)}) {
        std::vector<uint64_t> part(n);
        std::iota(part.begin(), part.end(), next);
        next += n;
        b.append(part);
        expected.insert(expected.end(), part.begin(), part.end());
        EXPECT_EQ(b.size(), expected.size());
    }
    const std::vector<uint64_t> out = b.release();
    EXPECT_EQ(out, expected);
    EXPECT_EQ(out.capacity(), expected.size());
    EXPECT_TRUE(b.empty());
    // Usable again after a release.
    b.append(expected.data(), 2);
    EXPECT_EQ(b.release(), std::vector<uint64_t>(expected.begin(), expected.begin() + 2));
    EXPECT_TRUE(Buffer().release().empty());
}

}  // namespace
}  // namespace vdb_bake
