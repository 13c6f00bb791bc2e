#include "vdb_bake/cache/filtered_query.h"

#include <algorithm>
#include <cmath>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

CacheFilter parseCacheFilter(const std::string& s) {
    if (s == "nearest") return CacheFilter::Nearest;
    if (s == "trilinear") return CacheFilter::Trilinear;
    if (s == "mip") return CacheFilter::Mip;
    throw UsageError("--filter: unknown filter '" + s + "' (use nearest, trilinear or mip)");
}

const char* cacheFilterName(CacheFilter f) {
    switch (f) {
        case CacheFilter::Nearest: return "nearest";
        case CacheFilter::Trilinear: return "trilinear";
        case CacheFilter::Mip: return "mip";
    }
    return "?";
}

FilteredQuery::FilteredQuery(const OctreeCache& cache, float bias)
    : mInvVoxel0(float(1.0 / cache.voxelSize())), mBias(bias) {
    auto add = [&](const OctreeCache& level) {
        Level l;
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
        const float u = (p[k] - L.origin[k]) * L.invVoxel;  // level index space, centres at integers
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
        q.prefetchVoxel(openvdb::Coord(base[0] + (corner >> 2), base[1] + ((corner >> 1) & 1), base[2] + (corner & 1)));
}

bool FilteredQuery::trilinearAt(int level, const int base[3], const float frac[3], const openvdb::Vec3f& n,
                                const openvdb::Vec3f& p, openvdb::Vec3f& out) {
    // Corner i = (dx << 2) | (dy << 1) | dz. A zero weight (the point on a centre plane) skips
    // that side of the stencil.
    float w[8];
    for (int corner = 0; corner < 8; ++corner)
        w[corner] = ((corner & 4) ? frac[0] : 1.f - frac[0]) * ((corner & 2) ? frac[1] : 1.f - frac[1]) *
                    ((corner & 1) ? frac[2] : 1.f - frac[2]);
    openvdb::Vec3f e[8];
    const int found = mLevels[size_t(level)].query->lookupStencil(
        openvdb::Coord(base[0], base[1], base[2]), w, n, e, &p);
    openvdb::Vec3f sum(0.f);
    float weightSum = 0.f;
    for (int corner = 0; corner < 8; ++corner)
        if (found & (1 << corner)) {
            sum += w[corner] * e[corner];
            weightSum += w[corner];
        }
    if (!(weightSum > 0.f)) {
        out = openvdb::Vec3f(0.f);
        return false;
    }
    out = sum / weightSum;
    return true;
}

bool FilteredQuery::trilinear(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                              openvdb::Vec3f& out) {
    int base[3];
    float frac[3];
    stencil(level, p, base, frac);
    return trilinearAt(level, base, frac, n, p, out);
}

openvdb::Vec3f FilteredQuery::blend(float lod, const openvdb::Vec3f& p, const openvdb::Vec3f& n) {
    mLevelSum += lod;
    ++mLevelLookups;
    const int l0 = std::min(int(lod), levels());
    const float t = lod - float(l0);
    openvdb::Vec3f e0, e1;
    const bool has0 = trilinear(l0, p, n, e0);
    if (t <= 0.f || l0 == levels()) return e0;
    const bool has1 = trilinear(l0 + 1, p, n, e1);
    if (has0 && has1) return (1.f - t) * e0 + t * e1;
    return has0 ? e0 : e1;  // renormalised over the level that has the surface
}

openvdb::Vec3f FilteredQuery::lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n, float footprint) {
    return blend(levelOf(footprint), p, n);
}

void FilteredQuery::lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                                openvdb::Vec3f* out, size_t count) {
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
