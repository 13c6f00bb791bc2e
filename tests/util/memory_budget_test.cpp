// --memory-limit sizes: parsing, printing, and the refusal message.
#include "vdb_bake/util/memory_budget.h"

#include <gtest/gtest.h>

namespace vdb_bake {
namespace {

TEST(ByteSize, ParsesBinaryUnits) {
    EXPECT_EQ(parseByteSize("512M", "--memory-limit"), 512ull << 20);
    EXPECT_EQ(parseByteSize("4G", "--memory-limit"), 4ull << 30);
    EXPECT_EQ(parseByteSize("1.5G", "--memory-limit"), 3ull << 29);
    EXPECT_EQ(parseByteSize("1.5g", "--memory-limit"), 3ull << 29);
    EXPECT_EQ(parseByteSize("2GiB", "--memory-limit"), 2ull << 30);
    EXPECT_EQ(parseByteSize("2GB", "--memory-limit"), 2ull << 30);
    EXPECT_EQ(parseByteSize("64k", "--memory-limit"), 64ull << 10);
    EXPECT_EQ(parseByteSize("1T", "--memory-limit"), 1ull << 40);
    EXPECT_EQ(parseByteSize("1000", "--memory-limit"), 1000u);
    EXPECT_EQ(parseByteSize("1000B", "--memory-limit"), 1000u);
}

void expectBad(const std::string& text, const std::string& why) {
    try {
        parseByteSize(text, "--memory-limit");
        FAIL() << text << " accepted";
    } catch (const UsageError& e) {
        EXPECT_EQ(std::string(e.what()), "--memory-limit: " + why + ", got '" + text +
                                             "' (expected a size like 512M, 4G or 1.5G)");
    }
}

TEST(ByteSize, RejectsBadSizesNamingTheFlag) {
    expectBad("", "empty size");
    expectBad("abc", "not a number");
    expectBad("nan", "not a number");
    expectBad("inf", "not a number");
    expectBad("-1G", "must be > 0");
    expectBad("0", "must be at least 1 byte");
    expectBad("0.0001", "must be at least 1 byte");
    expectBad("1.5X", "unknown unit 'X'");
    expectBad("4GX", "unknown unit 'GX'");
    expectBad("1 G", "unknown unit ' G'");
    expectBad("1.2.3G", "unknown unit '.3G'");
    expectBad("99999999999T", "too large");
}

TEST(ByteSize, Formats) {
    EXPECT_EQ(formatBytes(17), "17 B");
    EXPECT_EQ(formatBytes(3ull << 29), "1.50 GiB");
    EXPECT_EQ(formatBytes(512ull << 20), "512 MiB");
    EXPECT_EQ(formatBytes(20ull << 20), "20.0 MiB");
}

TEST(MemoryBudget, RefusesOverTheLimitOnly) {
    EXPECT_NO_THROW(checkMemoryBudget(100, 100, "x"));
    EXPECT_NO_THROW(checkMemoryBudget(1ull << 40, 0, "x"));  // no limit
    try {
        checkMemoryBudget(3ull << 30, 2ull << 30, "cache ~1M voxels");
        FAIL();
    } catch (const BudgetError& e) {
        EXPECT_STREQ(e.what(), "memory_limit: estimated peak memory 3.00 GiB (cache ~1M voxels) exceeds "
                               "the limit of 2.00 GiB; nothing was done");
    }
}

}  // namespace
}  // namespace vdb_bake
