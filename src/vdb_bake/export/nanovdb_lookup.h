// The irradiance lookup of a `.nvdb` export (nanovdb_export.h), for GPU renderers: header-only,
// it includes NanoVDB alone (no OpenVDB, no vdb_bake header, no STL), and every function is
// `__hostdev__`, so CUDA, HIP and host C++ compile the same code.
//
// Pipeline position: cache -> .nvdb (export/nanovdb_export.h) -> **a GPU renderer's gather
// hits**. It answers what CacheQuery::lookup (cache/query.h) answers for the same (p, n), bit for
// bit: the voxel holding p after a step of kSideNudge voxels along n (the voxel holding p when
// that one is empty), the cluster of that voxel whose quantised normal has the largest
// |cos| > kNormalMatchCosine with n (the first on a tie), the side by the cosine's sign, and for
// the first piece of a split cluster the piece whose separator-plane cell holds p. The constants
// (match cosine, nudge, normal quantisation) are read from the file, where the exporter writes
// them from the query's own definitions; this header holds only the procedure, which
// tests/export/nanovdb_test.cpp checks against CacheQuery on 1e5 gather hits.
//
// Exactness: every float operation is the query's, in the query's order, with no fused
// multiply-add (CUDA and HIP contract a*b+c into an FMA by default: the device path uses
// __fmul_rn / __fadd_rn, which are never contracted). Host code must not be compiled with
// -ffp-contract=fast on an FMA target (-march=haswell and later with GCC) for bit-exact answers.
// docs/CACHE_FORMAT.md, "NanoVDB export", gives the layout and the same rule for PNanoVDB.h.
#pragma once

#include <nanovdb/NanoVDB.h>

namespace vdb_bake {
namespace nvdb {

/// Version of the `.nvdb` layout (LookupParams::version).
constexpr uint32_t kNvdbFormat = 1;

// Grid and blind-data names of the export (functions, so device code may use them too). Cluster
// layer k >= 1 appends "_k" ("irradiance_back_2").
__hostdev__ inline const char* clusterCountName() {
    return "cluster_count";
}
__hostdev__ inline const char* normalName() {
    return "normal";
}
__hostdev__ inline const char* irradianceName() {
    return "irradiance";
}
__hostdev__ inline const char* irradianceBackName() {
    return "irradiance_back";
}
__hostdev__ inline const char* piecesName() {
    return "cluster_pieces";
}
__hostdev__ inline const char* lookupBlindName() {
    return "vdb_bake_lookup";
}
__hostdev__ inline const char* groupsBlindName() {
    return "piece_groups";
}
__hostdev__ inline const char* planesBlindName() {
    return "piece_planes";
}
__hostdev__ inline const char* masksBlindName() {
    return "piece_masks";
}

/// Blind data `vdb_bake_lookup` of the `cluster_count` grid: the query's constants (32 bytes).
struct LookupParams {
    uint32_t version;   ///< kNvdbFormat
    uint32_t layers;    ///< cluster layers: grids normal[_k], irradiance[_k], irradiance_back[_k]
    float matchCosine;  ///< kNormalMatchCosine (0.7): a cluster serves n when |cos| > this
    float sideNudge;    ///< CacheQuery::kSideNudge, voxels
    float normalScale;  ///< quantizeNormal's scale (32767): normals compared as int16
    uint32_t splitGroups;  ///< records in piece_groups
    uint32_t reserved[2];
};
static_assert(sizeof(LookupParams) == 32, "LookupParams is 32 bytes");

/// One split cluster (a group of >= 2 pieces) in blind data `piece_groups` of `cluster_pieces`
/// (32 bytes). The groups of one voxel are consecutive; `cluster_pieces` holds the first's index.
struct PieceGroupRecord {
    uint32_t layer;       ///< layer of the group's first piece; piece i is layer + i
    uint32_t count;       ///< pieces (>= 2)
    uint32_t planeBegin;  ///< first separator in piece_planes
    uint32_t planeCount;  ///< separators (<= 8)
    uint32_t maskBegin;   ///< first piece's side mask in piece_masks
    uint32_t last;        ///< 1 on the voxel's last group
    uint32_t reserved[2];
};
static_assert(sizeof(PieceGroupRecord) == 32, "PieceGroupRecord is 32 bytes");

/// The grids of one export, bound by bindNanoCache (pointers in the address space that will read
/// them: bind on the device with device pointers, or rebase host pointers).
struct NanoCache {
    const nanovdb::FloatGrid* clusterCount;
    /// 3 per layer, layer k at [3k]: normal, irradiance (front), irradiance_back.
    const nanovdb::Vec3fGrid* const* layers;
    const nanovdb::Int32Grid* pieces;
    const PieceGroupRecord* groups;
    const nanovdb::Vec4f* planes;  ///< (nx, ny, nz, w), world space
    const uint32_t* masks;
    LookupParams params;
};

/// bindNanoCache's answers.
enum BindStatus : int {
    kBound = 0,
    kMissingGrid = 1,      ///< a grid of the layout is not among the given ones
    kWrongGridType = 2,    ///< a grid has another value type
    kBadLookupParams = 3,  ///< `vdb_bake_lookup` missing, of another size or version
    kTooManyLayers = 4,    ///< more layers than the storage given
    kBadPieces = 5,        ///< piece_groups / piece_planes / piece_masks missing or mis-sized
};

namespace detail {

__hostdev__ inline bool sameName(const char* a, const char* b) {
    for (; *a && *a == *b; ++a, ++b) {
    }
    return *a == *b;
}

// "base" for layer 0, "base_k" after.
__hostdev__ inline void layerName(char* out, const char* base, uint32_t k) {
    while (*base) *out++ = *base++;
    if (k > 0) {
        *out++ = '_';
        char digits[10];
        int n = 0;
        for (; k > 0; k /= 10) digits[n++] = char('0' + k % 10);
        while (n > 0) *out++ = digits[--n];
    }
    *out = '\0';
}

__hostdev__ inline const nanovdb::GridData* findGrid(const void* const* grids, uint32_t count,
                                                     const char* name) {
    for (uint32_t i = 0; i < count; ++i) {
        const auto* g = static_cast<const nanovdb::GridData*>(grids[i]);
        if (g && sameName(g->mGridName, name)) return g;
    }
    return nullptr;
}

__hostdev__ inline const nanovdb::GridBlindMetaData* findBlind(const nanovdb::GridData* g,
                                                               const char* name) {
    for (uint32_t i = 0; i < g->mBlindMetadataCount; ++i) {
        const nanovdb::GridBlindMetaData* m = g->blindMetaData(i);
        if (sameName(m->mName, name)) return m;
    }
    return nullptr;
}

// The query's float arithmetic, never fused into an FMA.
__hostdev__ inline float mul(float a, float b) {
#if defined(__CUDA_ARCH__) || defined(__HIP_DEVICE_COMPILE__)
    return __fmul_rn(a, b);
#else
    return a * b;
#endif
}
__hostdev__ inline float add(float a, float b) {
#if defined(__CUDA_ARCH__) || defined(__HIP_DEVICE_COMPILE__)
    return __fadd_rn(a, b);
#else
    return a + b;
#endif
}

// CacheQuery::fastFloor: floor for |x| < 2^31.
__hostdev__ inline int fastFloor(float x) {
    const int i = int(x);
    return i - (x < float(i));
}

// quantizeNormal (cache/cache.h): lround(clamp(x, -1, 1) * scale), rounding half away from zero;
// exact (x - trunc(x) is exact below 2^23).
__hostdev__ inline float quantize(float x, float scale) {
    const float c = mul(x < -1.f ? -1.f : (x > 1.f ? 1.f : x), scale);
    int i = int(c);
    const float f = c - float(i);
    if (f >= 0.5f) ++i;
    if (f <= -0.5f) --i;
    return float(int16_t(i));
}

__hostdev__ inline uint32_t popcount(uint32_t v) {
    v = v - ((v >> 1) & 0x55555555u);
    v = (v & 0x33333333u) + ((v >> 2) & 0x33333333u);
    return (((v + (v >> 4)) & 0x0f0f0f0fu) * 0x01010101u) >> 24;
}

// The voxel of CacheQuery::voxelOf(p, n), with @p nudge = 0 for voxelOf(p).
__hostdev__ inline nanovdb::Coord voxelOf(const nanovdb::Map& map, const nanovdb::Vec3f& p,
                                          const nanovdb::Vec3f& n, float nudge) {
    int c[3];
    for (int a = 0; a < 3; ++a) {
        const float x = mul(add(p[a], -map.mVecF[a]), map.mInvMatF[4 * a]);
        const float t = add(x, 0.5f);
        c[a] = fastFloor(nudge == 0.f ? t : add(t, mul(nudge, n[a])));
    }
    return nanovdb::Coord(c[0], c[1], c[2]);
}

}  // namespace detail

/// Fills @p out from the grids of one export: @p grids holds @p count pointers to NanoVDB grids
/// (each the start of a grid, e.g. nanovdb::GridHandle::data() of every grid the file holds, in
/// any order); @p layerStorage receives 3 grid pointers per layer and must hold 3 * @p maxLayers.
/// Returns kBound, or what is wrong.
__hostdev__ inline int bindNanoCache(const void* const* grids, uint32_t count,
                                     const nanovdb::Vec3fGrid** layerStorage, uint32_t maxLayers,
                                     NanoCache& out) {
    const nanovdb::GridData* cc = detail::findGrid(grids, count, clusterCountName());
    if (!cc) return kMissingGrid;
    if (cc->mGridType != nanovdb::GridType::Float) return kWrongGridType;
    const nanovdb::GridBlindMetaData* lp = detail::findBlind(cc, lookupBlindName());
    if (!lp || lp->mElementCount != 1) return kBadLookupParams;
    out.params = *lp->getBlindData<LookupParams>();
    if (out.params.version != kNvdbFormat) return kBadLookupParams;
    if (out.params.layers > maxLayers) return kTooManyLayers;
    out.clusterCount = reinterpret_cast<const nanovdb::FloatGrid*>(cc);
    const char* const bases[3] = {normalName(), irradianceName(), irradianceBackName()};
    for (uint32_t k = 0; k < out.params.layers; ++k)
        for (int j = 0; j < 3; ++j) {
            char name[64];
            detail::layerName(name, bases[j], k);
            const nanovdb::GridData* g = detail::findGrid(grids, count, name);
            if (!g) return kMissingGrid;
            if (g->mGridType != nanovdb::GridType::Vec3f) return kWrongGridType;
            layerStorage[3 * k + uint32_t(j)] = reinterpret_cast<const nanovdb::Vec3fGrid*>(g);
        }
    out.layers = layerStorage;
    const nanovdb::GridData* pg = detail::findGrid(grids, count, piecesName());
    if (!pg) return kMissingGrid;
    if (pg->mGridType != nanovdb::GridType::Int32) return kWrongGridType;
    out.pieces = reinterpret_cast<const nanovdb::Int32Grid*>(pg);
    const nanovdb::GridBlindMetaData* gm = detail::findBlind(pg, groupsBlindName());
    const nanovdb::GridBlindMetaData* pm = detail::findBlind(pg, planesBlindName());
    const nanovdb::GridBlindMetaData* mm = detail::findBlind(pg, masksBlindName());
    if (!gm || !pm || !mm || gm->mElementCount != out.params.splitGroups) return kBadPieces;
    out.groups = gm->getBlindData<PieceGroupRecord>();
    out.planes = pm->getBlindData<nanovdb::Vec4f>();
    out.masks = mm->getBlindData<uint32_t>();
    return kBound;
}

/// How lookupIrradiance found its answer (for tests and debugging; optional).
struct LookupTrace {
    nanovdb::Coord voxel;  ///< index space: the voxel read
    bool fellBack;         ///< the nudged voxel was empty, so the voxel holding p was read
    int layer;             ///< cluster layer answered; -1 when no cluster matched (or no voxel)
    int side;              ///< 0 front, 1 back
    bool split;            ///< the match was a split cluster's first piece, resolved by position
};

/// Irradiance in W/m^2 at world-space @p p on the side of the surface that unit @p n (world
/// space) points to; black when no cluster matches: CacheQuery::lookup's answer (see the top).
__hostdev__ inline nanovdb::Vec3f lookupIrradiance(const NanoCache& c, const nanovdb::Vec3f& p,
                                                   const nanovdb::Vec3f& n,
                                                   LookupTrace* trace = nullptr) {
    if (trace) *trace = LookupTrace{nanovdb::Coord(0), false, -1, 0, false};
    const nanovdb::Map& map = c.clusterCount->map();
    auto countAcc = c.clusterCount->getAccessor();
    float count = 0.f;
    nanovdb::Coord v = detail::voxelOf(map, p, n, c.params.sideNudge);
    if (!countAcc.probeValue(v, count)) {
        // The stepped voxel is empty: the voxel holding p (a surface just inside the face).
        v = detail::voxelOf(map, p, n, 0.f);
        if (trace) trace->fellBack = true;
        if (!countAcc.probeValue(v, count)) return nanovdb::Vec3f(0.f);
    }
    if (trace) trace->voxel = v;
    const float scale = c.params.normalScale;
    float bestCos = detail::mul(c.params.matchCosine, scale);
    int best = -1, side = 0;
    const uint32_t layers = uint32_t(count);
    for (uint32_t k = 0; k < layers; ++k) {
        const nanovdb::Vec3f q = c.layers[3 * k]->tree().getValue(v);
        const float cosine =
            detail::add(detail::add(detail::mul(detail::quantize(q[0], scale), n[0]),
                                    detail::mul(detail::quantize(q[1], scale), n[1])),
                        detail::mul(detail::quantize(q[2], scale), n[2]));
        const float a = cosine < 0.f ? -cosine : cosine;
        if (a > bestCos) {
            bestCos = a;
            best = int(k);
            side = cosine > 0.f ? 0 : 1;
        }
    }
    if (best < 0) return nanovdb::Vec3f(0.f);
    int layer = best;
    int32_t g = 0;
    if (c.pieces->tree().probeValue(v, g)) {
        // Split clusters in this voxel: when the match is a group's first piece, the piece whose
        // cell of the group's separator planes holds p (ClusterPieces::pieceAt).
        for (;; ++g) {
            const PieceGroupRecord& r = c.groups[g];
            if (r.layer == uint32_t(best)) {
                uint32_t m = 0;
                for (uint32_t k = 0; k < r.planeCount; ++k) {
                    const nanovdb::Vec4f& s = c.planes[r.planeBegin + k];
                    const float d =
                        detail::add(detail::add(detail::mul(s[0], p[0]), detail::mul(s[1], p[1])),
                                    detail::mul(s[2], p[2]));
                    if (d > s[3]) m |= 1u << k;
                }
                uint32_t bestBits = 64;
                for (uint32_t i = 0; i < r.count; ++i) {
                    const uint32_t bits = detail::popcount(c.masks[r.maskBegin + i] ^ m);
                    if (bits < bestBits) {
                        layer = best + int(i);
                        bestBits = bits;
                    }
                }
                if (trace) trace->split = true;
                break;
            }
            if (r.last) break;
        }
    }
    if (trace) {
        trace->layer = layer;
        trace->side = side;
    }
    return c.layers[3 * layer + 1 + side]->tree().getValue(v);
}

}  // namespace nvdb
}  // namespace vdb_bake
