#include "vdb_bake/cache/filtered_query.h"

#include <algorithm>
#include <cmath>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

CacheFilter parseCacheFilter(const std::string& s) {
    return parseEnum(kCacheFilterNames, s, "filter", "filter");
}

void validateMipBias(double bias) {
    if (!(std::abs(bias) <= double(kMaxMipBias)))
        throw UsageError(VDB_OPT("mip_bias") ": must be in [-" + std::to_string(int(kMaxMipBias)) +
                         ", " + std::to_string(int(kMaxMipBias)) + "] levels");
}

const char* cacheFilterName(CacheFilter f) {
    return enumName(kCacheFilterNames, f);
}

FilteredQuery::FilteredQuery(const OctreeCache& cache, float bias)
    : mInvVoxel0(float(1.0 / cache.voxelSize())), mBias(bias) {
    const std::vector<std::vector<uint64_t>>* splitBits =
        cache.mipLevelCount() ? &cache.mipSplitBits() : nullptr;
    auto add = [&](const OctreeCache& level) {
        Level l;
        if (!mLevels.empty() && splitBits) {
            const std::vector<uint64_t>& bits = (*splitBits)[mLevels.size() - 1];
            if (!bits.empty()) l.splitBits = &bits;
        }
        l.query = std::make_unique<CacheQuery>(level);
        l.origin = openvdb::Vec3f(level.transform().indexToWorld(openvdb::Vec3d(0.0)));
        l.invVoxel = float(1.0 / level.voxelSize());
        mLevels.push_back(std::move(l));
    };
    add(cache);
    for (const OctreeCache& m : cache.mipLevels()) add(m);
}

float FilteredQuery::levelOf(float footprint) const {
    if (!(footprint > 0.f)) return 0.f;
    const float lod = std::log2(footprint * mInvVoxel0) + mBias;
    return std::clamp(lod, 0.f, float(levels()));
}

namespace {
// floor() without a libm call (baseline x86-64 has no SSE4.1 round instruction).
inline int fastFloor(float x) {
    const int i = int(x);
    return i - (x < float(i));
}
}  // namespace

void FilteredQuery::stencil(int level, const openvdb::Vec3f& p, int base[3], float frac[3]) const {
    const Level& L = mLevels[size_t(level)];
    for (int k = 0; k < 3; ++k) {
        const float u =
            (p[k] - L.origin[k]) * L.invVoxel;  // level index space, centres at integers
        base[k] = fastFloor(u);
        frac[k] = u - float(base[k]);
    }
}

void FilteredQuery::prefetchStencil(int level, const openvdb::Vec3f& p) const {
    int base[3];
    float frac[3];
    stencil(level, p, base, frac);
    // Every corner: a wall is active in only half of them, and those rows of the leaf are
    // different cache lines.
    const CacheQuery& q = *mLevels[size_t(level)].query;
    for (int corner = 0; corner < 8; ++corner)
        q.prefetchVoxel(openvdb::Coord(base[0] + (corner >> 2), base[1] + ((corner >> 1) & 1),
                                       base[2] + (corner & 1)));
}

int FilteredQuery::trilinearAt(int level, const int base[3], const float frac[3],
                               const openvdb::Vec3f& n, const openvdb::Vec3f& p,
                               openvdb::Vec3f& out) {
    // Corner i = (dx << 2) | (dy << 1) | dz. A zero weight (the point on a centre plane) skips
    // that side of the stencil.
    float w[8];
    for (int corner = 0; corner < 8; ++corner)
        w[corner] = ((corner & 4) ? frac[0] : 1.f - frac[0]) *
                    ((corner & 2) ? frac[1] : 1.f - frac[1]) *
                    ((corner & 1) ? frac[2] : 1.f - frac[2]);
    const Level& L = mLevels[size_t(level)];
    const QueryRecord* rec[8];
    int side[8];
    int32_t voxel[8];
    const int found =
        L.query->matchStencil(openvdb::Coord(base[0], base[1], base[2]), w, n, rec, side, voxel);
    int result = kFound;
    if (level == 0) {
        uint16_t links = 0;
        for (int corner = 0; corner < 8; ++corner)
            if (found & (1 << corner)) links |= rec[corner]->link;
        if (__builtin_expect(links & kSplitBit, 0))
            return separated(base, frac, w, found, rec, side, n, p, out);
    } else if (L.splitBits) {
        for (int corner = 0; corner < 8; ++corner)
            if ((found & (1 << corner)) &&
                ((*L.splitBits)[size_t(voxel[corner]) >> 6] >> (voxel[corner] & 63) & 1))
                result = kSplitBelow;
    }
    openvdb::Vec3f sum(0.f);
    float weightSum = 0.f;
    for (int corner = 0; corner < 8; ++corner)
        if (found & (1 << corner)) {
            const float* e = rec[corner]->irradiance[side[corner]];
            sum += w[corner] * openvdb::Vec3f(e[0], e[1], e[2]);
            weightSum += w[corner];
        }
    if (!(weightSum > 0.f)) {
        out = openvdb::Vec3f(0.f);
        return kNotFound;
    }
    out = sum / weightSum;
    return result;
}

int FilteredQuery::separated(const int base[3], const float frac[3], const float w[8], int found,
                             const QueryRecord* const rec[8], const int side[8],
                             const openvdb::Vec3f& n, const openvdb::Vec3f& p,
                             openvdb::Vec3f& out) {
    const CacheQuery& q = *mLevels[0].query;
    const ClusterPieces& pieces = q.cache().pieces();
    const QueryRecord* table = q.table();
    // The query's own corner: the voxel the nearest lookup reads (CacheQuery::voxelOf(p, n), else
    // the voxel holding p).
    int own = 0, plain = 0;
    for (int k = 0; k < 3; ++k) {
        own |= int(frac[k] + CacheQuery::kSideNudge * n[k] >= 0.5f) << (2 - k);
        plain |= int(frac[k] >= 0.5f) << (2 - k);
    }
    if (!(found & (1 << own))) own = (found & (1 << plain)) ? plain : -1;
    const PieceGroup* ownGroup = nullptr;
    uint32_t ownMask = 0;
    const int32_t* records;
    if (own >= 0 && (rec[own]->link & kSplitBit)) {
        ownGroup = q.splitGroup(rec[own], &records);
        if (ownGroup) ownMask = pieces.maskOf(*ownGroup, p);
    }
    const Level& L = mLevels[0];
    openvdb::Vec3f sum(0.f);
    float weightSum = 0.f;
    for (int corner = 0; corner < 8; ++corner) {
        if (!(found & (1 << corner))) continue;
        const float* e;
        openvdb::Vec3f
            at;  // where the sample lies, for the test against the own piece's separators
        const PieceGroup* g =
            (rec[corner]->link & kSplitBit) ? q.splitGroup(rec[corner], &records) : nullptr;
        if (g) {
            // A split neighbour answers with its piece on p's side of all its separators, or not
            // at all; the own voxel with the piece holding p, as the nearest lookup.
            int piece = -1;
            if (corner == own) {
                piece = pieces.pieceAt(*g, p);
            } else {
                const uint32_t m = pieces.maskOf(*g, p);
                for (int i = 0; i < g->count; ++i)
                    if (pieces.masks[size_t(g->pieceBegin + i)] == m) piece = i;
            }
            if (piece < 0) continue;
            e = table[records[piece]].irradiance[side[corner]];
            at = pieces.points[size_t(g->pieceBegin + piece)];
        } else {
            e = rec[corner]->irradiance[side[corner]];
            // The voxel centre moved along n into p's tangent plane: a neighbour standing on the
            // surface p is on.
            const openvdb::Vec3f c = L.origin + openvdb::Vec3f(float(base[0] + (corner >> 2)),
                                                               float(base[1] + ((corner >> 1) & 1)),
                                                               float(base[2] + (corner & 1))) /
                                                    L.invVoxel;
            at = c - n * n.dot(c - p);
        }
        if (corner != own && ownGroup && pieces.maskOf(*ownGroup, at) != ownMask) continue;
        sum += w[corner] * openvdb::Vec3f(e[0], e[1], e[2]);
        weightSum += w[corner];
    }
    if (!(weightSum > 0.f)) {
        out = openvdb::Vec3f(0.f);
        return kNotFound;
    }
    out = sum / weightSum;
    return kFound;
}

bool FilteredQuery::trilinear(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                              openvdb::Vec3f& out) {
    int base[3];
    float frac[3];
    stencil(level, p, base, frac);
    return trilinearAt(level, base, frac, n, p, out) != kNotFound;
}

int FilteredQuery::trilinearLevel(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                                  openvdb::Vec3f& out) {
    int base[3];
    float frac[3];
    stencil(level, p, base, frac);
    return trilinearAt(level, base, frac, n, p, out);
}

openvdb::Vec3f FilteredQuery::blend(float lod, const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
    mLevelSum += lod;
    ++mLevelLookups;
    int l0 = std::min(int(lod), levels());
    float t = lod - float(l0);
    openvdb::Vec3f e0, e1;
    int has0 = trilinearLevel(l0, p, n, e0);
    // A stencil over a coarse voxel that merged a split cluster's pieces: the finer levels, down
    // to level 0 where the pieces are kept apart.
    while (has0 == kSplitBelow) {
        --l0;
        t = 0.f;
        has0 = trilinearLevel(l0, p, n, e0);
    }
    if (t <= 0.f || l0 == levels()) return e0;
    const int has1 = trilinearLevel(l0 + 1, p, n, e1);
    if (has1 == kSplitBelow) return e0;
    if (has0 && has1) return (1.f - t) * e0 + t * e1;
    return has0 ? e0 : e1;  // renormalised over the level that has the surface
}

openvdb::Vec3f FilteredQuery::lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                                     float footprint) {
    return blend(levelOf(footprint), p, n);
}

void FilteredQuery::lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n,
                                const float* footprint, openvdb::Vec3f* out, size_t count) {
    if (!footprint) {
        for (size_t k = 0; k < count; ++k) prefetchStencil(0, p[k]);
        for (size_t k = 0; k < count; ++k) trilinear(0, p[k], n[k], out[k]);
        return;
    }
    mBatchLod.resize(count);
    for (size_t k = 0; k < count; ++k) {
        const float lod = levelOf(footprint[k]);
        mBatchLod[k] = lod;
        // Levels >= 2 hold 1/16 of level 0's records or fewer and mostly stay in cache.
        const int l0 = std::min(int(lod), levels());
        if (l0 < 2) prefetchStencil(l0, p[k]);
        if (l0 < 1 && lod > 0.f && levels() > 0) prefetchStencil(1, p[k]);
    }
    for (size_t k = 0; k < count; ++k) out[k] = blend(mBatchLod[k], p[k], n[k]);
}

}  // namespace vdb_bake
