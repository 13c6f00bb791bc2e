#include "vdb_bake/util/memory_budget.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <unistd.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vdb_bake {

uint64_t physicalMemoryBytes() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGESIZE);
    return pages > 0 && size > 0 ? uint64_t(pages) * uint64_t(size) : 0;
}

void pinMallocThresholds() {
#if defined(__GLIBC__)
    // Setting either disables glibc's dynamic adjustment of both (mallopt(3)).
    ::mallopt(M_MMAP_THRESHOLD, int(kPinnedMmapThreshold));
    ::mallopt(M_TRIM_THRESHOLD, int(kPinnedTrimThreshold));
#endif
}

uint64_t parseByteSize(const std::string& text, const std::string& flag) {
    auto bad = [&](const std::string& why) -> UsageError {
        return UsageError(flag + ": " + why + ", got '" + text +
                          "' (expected a size like 512M, 4G or 1.5G)");
    };
    if (text.empty()) throw bad("empty size");
    // strtod would accept "nan", "inf", hex and leading blanks; only digits and one dot here.
    size_t i = text[0] == '+' ? 1 : 0;  // "+5G" like "+5" for every number flag
    bool digits = false, dot = false;
    for (; i < text.size(); ++i) {
        const char c = text[i];
        if (std::isdigit(static_cast<unsigned char>(c)))
            digits = true;
        else if (c == '.' && !dot)
            dot = true;
        else
            break;
    }
    if (!digits) throw bad(text[0] == '-' ? "must be > 0" : "not a number");
    const double value = std::strtod(text.substr(0, i).c_str(), nullptr);  // decimal digits only
    std::string suffix = text.substr(i);
    for (auto& c : suffix) c = char(std::toupper(static_cast<unsigned char>(c)));
    double scale = 1.0;
    if (!suffix.empty() && suffix != "B") {
        const char unit = suffix[0];
        const std::string rest = suffix.substr(1);
        if (rest != "" && rest != "B" && rest != "IB")
            throw bad("unknown unit '" + text.substr(i) + "'");
        switch (unit) {
            case 'K':
                scale = 0x1p10;
                break;
            case 'M':
                scale = 0x1p20;
                break;
            case 'G':
                scale = 0x1p30;
                break;
            case 'T':
                scale = 0x1p40;
                break;
            default:
                throw bad("unknown unit '" + text.substr(i) + "'");
        }
    }
    const double bytes = value * scale;
    if (!(bytes >= 1.0)) throw bad("must be at least 1 byte");
    if (bytes > 0x1p60) throw bad("too large");
    return uint64_t(std::llround(bytes));
}

std::string formatBytes(uint64_t bytes) {
    const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
    double v = double(bytes);
    int u = 0;
    while (v >= 1024.0 && u < 4) {
        v /= 1024.0;
        ++u;
    }
    char buf[32];
    if (u == 0)
        std::snprintf(buf, sizeof buf, "%llu B", (unsigned long long)bytes);
    else
        std::snprintf(buf, sizeof buf,
                      v < 10    ? "%.2f %s"
                      : v < 100 ? "%.1f %s"
                                : "%.0f %s",
                      v, units[u]);
    return buf;
}

void checkMemoryBudget(uint64_t estimateBytes, uint64_t limitBytes, const std::string& what,
                       const std::string& flag) {
    if (limitBytes == 0 || estimateBytes <= limitBytes) return;
    throw BudgetError(flag + ": estimated peak memory " + formatBytes(estimateBytes) + " (" + what +
                      ") exceeds the limit of " + formatBytes(limitBytes) + "; nothing was done");
}

}  // namespace vdb_bake
