#include "vdb_bake/photons/photon_dump.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {
bool hitLess(const DumpedHit& a, const DumpedHit& b) {
    return a.photon != b.photon ? a.photon < b.photon : a.bounce < b.bounce;
}
}  // namespace

PhotonDump::PhotonDump(uint64_t limit) : mLimit(limit) {
    VDB_BAKE_CHECK(limit >= 1, "dump limit >= 1");
}

void PhotonDump::add(std::vector<DumpedHit>& hits) {
    std::lock_guard<std::mutex> lock(mMutex);
    const uint64_t s = mStride.load();
    for (const DumpedHit& h : hits)
        if (h.photon % s == 0) mHits.push_back(h);
    hits.clear();
    prune();
}

void PhotonDump::prune() {
    while (mHits.size() > mLimit) {
        const bool onlyFirst = std::all_of(mHits.begin(), mHits.end(),
                                           [](const DumpedHit& h) { return h.photon == 0; });
        if (onlyFirst) {
            // Photon 0 alone has more hits than the limit (see the header).
            std::sort(mHits.begin(), mHits.end(), hitLess);
            mHits.resize(size_t(mLimit));
            mTruncated = true;
            return;
        }
        const uint64_t s = 2 * mStride.load();
        mStride.store(s);
        mHits.erase(std::remove_if(mHits.begin(), mHits.end(),
                                   [s](const DumpedHit& h) { return h.photon % s != 0; }),
                    mHits.end());
    }
}

std::vector<DumpedHit> PhotonDump::sorted() const {
    std::vector<DumpedHit> out = mHits;
    std::sort(out.begin(), out.end(), hitLess);
    return out;
}

}  // namespace vdb_bake
