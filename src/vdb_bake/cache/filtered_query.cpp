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

bool FilteredQuery::trilinear(int level, const openvdb::Vec3f& p, const openvdb::Vec3f& n,
                              openvdb::Vec3f& out) {
    Level& L = mLevels[size_t(level)];
    int base[3];
    float frac[3];
    for (int k = 0; k < 3; ++k) {
        const float u = (p[k] - L.origin[k]) * L.invVoxel;  // level index space, centres at integers
        const float b = std::floor(u);
        base[k] = int(b);
        frac[k] = u - b;
    }
    openvdb::Vec3f sum(0.f);
    float weightSum = 0.f;
    for (int corner = 0; corner < 8; ++corner) {
        float w = 1.f;
        int ijk[3];
        for (int k = 0; k < 3; ++k) {
            const bool up = (corner >> (2 - k)) & 1;
            w *= up ? frac[k] : 1.f - frac[k];
            ijk[k] = base[k] + int(up);
        }
        if (w <= 0.f) continue;  // on a centre plane: that side of the stencil does not count
        openvdb::Vec3f e;
        if (L.query->lookupVoxel(openvdb::Coord(ijk[0], ijk[1], ijk[2]), n, e)) {
            sum += w * e;
            weightSum += w;
        }
    }
    if (!(weightSum > 0.f)) {
        out = openvdb::Vec3f(0.f);
        return false;
    }
    out = sum / weightSum;
    return true;
}

openvdb::Vec3f FilteredQuery::lookup(const openvdb::Vec3f& p, const openvdb::Vec3f& n, float footprint) {
    const float lod = levelOf(footprint);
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

void FilteredQuery::lookupBatch(const openvdb::Vec3f* p, const openvdb::Vec3f* n, const float* footprint,
                                openvdb::Vec3f* out, size_t count) {
    for (size_t k = 0; k < count; ++k) {
        if (footprint) {
            out[k] = lookup(p[k], n[k], footprint[k]);
        } else {
            trilinear(0, p[k], n[k], out[k]);
        }
    }
}

}  // namespace vdb_bake
