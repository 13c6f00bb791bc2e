// `bake --dump-photons`: a bounded, unbiased sample of the photon hits of a bake, for looking at
// the photons themselves in Houdini (a point cloud) or vdb_print.
//
// Pipeline position: photons -> **dump file**, beside the cache (the octree bake itself never
// stores photons). tracePhotons() hands every batch's hits to a PhotonDump.
//
// Sampling: whole photon paths are kept, by photon index: photon p is kept iff p % stride == 0.
// The stride starts at 1 and doubles whenever the hits kept so far exceed the limit (dropping
// the photons that the doubled stride excludes), so at the end it is the smallest power of two
// whose kept hits fit: a function of the photons alone, identical at any thread count. Every
// photon is kept with probability 1/stride independent of its path (photon p's random numbers
// come from its own stream, Rng(seed, p)), and each kept point's power is multiplied by the
// stride, so any sum over the dump is an unbiased estimate of the same sum over all hits.
// Memory: at most `limit` hits plus one batch in flight (48 bytes each).
// Edge case: when a single photon path has more hits than the limit (a limit below the bounce
// count), the stride cannot separate it; its first `limit` hits are kept and `dump_truncated`
// says so (that dump is no longer unbiased).
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "vdb_bake/util/openvdb.h"

namespace vdb_bake {

/// One photon-surface hit as dumped.
struct DumpedHit {
    uint64_t photon;          ///< photon index
    int32_t bounce;           ///< 0 = first hit after leaving the light
    openvdb::Vec3f position;  ///< world space
    openvdb::Vec3f normal;    ///< unit geometric normal on the side the photon arrived from
    openvdb::Vec3f power;     ///< W carried by the photon at this hit (not yet scaled by stride)

    bool operator==(const DumpedHit& o) const {
        return photon == o.photon && bounce == o.bounce && position == o.position &&
               normal == o.normal && power == o.power;
    }
};

/// Default --dump-limit.
inline constexpr uint64_t kDefaultDumpLimit = 1000000;
/// Largest --dump-limit.
inline constexpr uint64_t kMaxDumpLimit = 1000000000;

class PhotonDump {
public:
    /// @param limit  most hits kept (>= 1)
    explicit PhotonDump(uint64_t limit);

    /// Whether photon @p p may still be kept (cheap; call before collecting its hits).
    bool wants(uint64_t p) const { return p % mStride.load(std::memory_order_relaxed) == 0; }
    /// Adds one batch's hits (any photons, any order); thread-safe.
    void add(std::vector<DumpedHit>& hits);
    /// Counts @p n hits seen in total (kept or not); thread-safe.
    void countHits(uint64_t n) { mTotalHits += n; }

    /// The kept hits in (photon, bounce) order; call after the bake.
    std::vector<DumpedHit> sorted() const;
    uint64_t limit() const { return mLimit; }
    uint64_t stride() const { return mStride.load(); }
    uint64_t totalHits() const { return mTotalHits.load(); }
    bool truncated() const { return mTruncated; }

private:
    void prune();  // mMutex held

    uint64_t mLimit;
    std::atomic<uint64_t> mStride{1};
    std::atomic<uint64_t> mTotalHits{0};
    std::mutex mMutex;
    std::vector<DumpedHit> mHits;
    bool mTruncated = false;
};

}  // namespace vdb_bake
