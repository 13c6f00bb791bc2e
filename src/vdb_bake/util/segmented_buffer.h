// An append-only array in large segments, released into one exact-size std::vector segment by
// segment, so that building an array of unknown final size never holds two copies of it: a
// std::vector that grows holds its old and new buffers at once (up to 3x the data), and a
// vector reserved for an upper bound reports (and, under strict overcommit, commits) memory it
// never uses. Here the peak is the data plus one segment.
//
// Segments are kSegmentBytes each, far above glibc's largest dynamic mmap threshold (32 MiB), so
// each is its own mapping: freeing one returns its pages to the system at once, and the untouched
// tail of the last segment never becomes resident.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>
#include <vector>

namespace vdb_bake {

/// @p SegmentBytes: the segments' size (tests use small ones).
template <typename T, size_t SegmentBytes = (size_t(64) << 20)>
class SegmentedBuffer {
    static_assert(std::is_trivially_copyable_v<T>, "segments are copied as bytes");

public:
    static constexpr size_t kSegmentBytes = SegmentBytes;
    static constexpr size_t kSegmentSize = std::max<size_t>(1, kSegmentBytes / sizeof(T));

    size_t size() const { return mSize; }
    bool empty() const { return mSize == 0; }

    void append(const T* data, size_t n) {
        while (n > 0) {
            if (mSize == mSegments.size() * kSegmentSize) {
                // Raw memory, not constructed: pages stay untouched until written.
                void* p = std::malloc(kSegmentSize * sizeof(T));
                if (!p) throw std::bad_alloc();
                mSegments.emplace_back(static_cast<T*>(p));
            }
            const size_t at = mSize % kSegmentSize;
            const size_t k = std::min(n, kSegmentSize - at);
            std::memcpy(static_cast<void*>(mSegments.back().get() + at), data, k * sizeof(T));
            data += k;
            n -= k;
            mSize += k;
        }
    }
    void append(const std::vector<T>& v) { append(v.data(), v.size()); }

    /// The elements in append order in a vector of exactly size() elements; the buffer is empty
    /// afterwards. Each segment is freed as soon as it is copied.
    std::vector<T> release() {
        std::vector<T> out;
        out.reserve(mSize);
        for (size_t s = 0; s < mSegments.size(); ++s) {
            const T* seg = mSegments[s].get();
            out.insert(out.end(), seg, seg + std::min(kSegmentSize, mSize - s * kSegmentSize));
            mSegments[s].reset();
        }
        mSegments.clear();
        mSize = 0;
        return out;
    }

private:
    struct Free {
        void operator()(T* p) const { std::free(p); }
    };
    std::vector<std::unique_ptr<T, Free>> mSegments;
    size_t mSize = 0;
};

}  // namespace vdb_bake
