#include "vdb_bake/voxelize/voxelize.h"

#include "vdb_bake/scene/texture.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>

#include "vdb_bake/util/error.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/segmented_buffer.h"
#include "vdb_bake/version.h"
#include "vdb_bake/voxelize/pieces.h"
#include "vdb_bake/voxelize/tri_box.h"

namespace vdb_bake {

namespace {

// Slack (index-space units) added to the analytically computed candidate range of a column, so
// that rounding in the plane evaluation never drops a voxel; the exact test decides.
constexpr double kCandidateSlack = 1e-6;

// A voxel coordinate packed into 64 bits (21 bits per axis, offset so that the packed values
// order like openvdb::Coord's operator<: x, then y, then z), so the sort of the touches compares
// integers. Coordinates lie in [0, kMaxResolution) along every axis (voxel 0 is centred on the
// bbox minimum), far inside the 21 bits.
constexpr int kKeyBits = 21;
constexpr int32_t kKeyOffset = 1 << (kKeyBits - 1);
constexpr uint64_t kKeyMask = (uint64_t(1) << kKeyBits) - 1;

uint64_t voxelKey(const openvdb::Coord& c) {
    for (int a = 0; a < 3; ++a)
        VDB_BAKE_CHECK(c[a] >= -kKeyOffset && c[a] < kKeyOffset,
                       "voxel coordinate out of key range");
    auto field = [](int32_t x) { return uint64_t(uint32_t(x + kKeyOffset)) & kKeyMask; };
    return (field(c.x()) << (2 * kKeyBits)) | (field(c.y()) << kKeyBits) | field(c.z());
}

openvdb::Coord keyVoxel(uint64_t k) {
    auto axis = [&](int shift) { return int32_t((k >> shift) & kKeyMask) - kKeyOffset; };
    return openvdb::Coord(axis(2 * kKeyBits), axis(kKeyBits), axis(0));
}

// Sorts touches that arrive in triangle order (chunk after chunk of pass 1) by (voxel, triangle)
// with the voxels in the order OctreeCache's index tree iterates them (its Tree3<int32_t, 5, 3>:
// 256^3-voxel internal nodes by origin, x then y then z; their 32^3 leaves by offset, x-major;
// each leaf's 8^3 voxels by offset, x-major), so the clustering pass writes clusters where the
// cache keeps them and OctreeCache::assignInTreeOrder takes them without a copy. A stable LSD
// radix sort, 11 bits a pass, of a packed key: the internal node's fields packed to the bits the
// scene's range needs, then 5 + 5 + 5 leaf bits and 3 + 3 + 3 voxel bits (about 30 bits at
// resolution 1024: three passes). Keys (voxel, triangle) are unique, so the order is that of
// sorting by both.
void sortTouches(std::vector<VoxelTouch>& touches) {
    if (touches.size() < 2) return;
    // Fields are coordinates + kKeyOffset (a multiple of 256): the same nodes and offsets.
    constexpr int kNodeShift = 8, kLeafShift = 3;
    uint64_t mn[3] = {kKeyMask, kKeyMask, kKeyMask}, mx[3] = {0, 0, 0};
    auto field = [](uint64_t key, int a) { return (key >> ((2 - a) * kKeyBits)) & kKeyMask; };
    for (const VoxelTouch& t : touches)
        for (int a = 0; a < 3; ++a) {
            const uint64_t node = field(t.key, a) >> kNodeShift;
            mn[a] = std::min(mn[a], node);
            mx[a] = std::max(mx[a], node);
        }
    int bits[3];
    for (int a = 0; a < 3; ++a) {
        bits[a] = 0;
        while ((mx[a] - mn[a]) >> bits[a]) ++bits[a];
    }
    constexpr int kInNodeBits = 3 * kNodeShift;  // 15 leaf bits + 9 voxel bits
    auto packed = [&](uint64_t key) {
        const uint64_t x = field(key, 0), y = field(key, 1), z = field(key, 2);
        const uint64_t node = (((x >> kNodeShift) - mn[0]) << (bits[1] + bits[2])) |
                              (((y >> kNodeShift) - mn[1]) << bits[2]) |
                              ((z >> kNodeShift) - mn[2]);
        constexpr uint64_t kLeafMask = (1u << (kNodeShift - kLeafShift)) - 1, kVoxelMask = 7;
        const uint64_t leaf = (((x >> kLeafShift) & kLeafMask) << 10) |
                              (((y >> kLeafShift) & kLeafMask) << 5) |
                              ((z >> kLeafShift) & kLeafMask);
        const uint64_t voxel = ((x & kVoxelMask) << 6) | ((y & kVoxelMask) << 3) | (z & kVoxelMask);
        return (node << kInNodeBits) | (leaf << 9) | voxel;
    };
    constexpr int kDigitBits = 11;
    constexpr size_t kBuckets = size_t(1) << kDigitBits;
    const int totalBits = bits[0] + bits[1] + bits[2] + kInNodeBits;
    const int passes = (totalBits + kDigitBits - 1) / kDigitBits;
    std::vector<size_t> count(size_t(passes) * kBuckets, 0);
    for (const VoxelTouch& t : touches) {
        const uint64_t k = packed(t.key);
        for (int p = 0; p < passes; ++p)
            ++count[size_t(p) * kBuckets + ((k >> (p * kDigitBits)) & (kBuckets - 1))];
    }
    std::vector<VoxelTouch> tmp(touches.size());
    for (int p = 0; p < passes; ++p) {
        size_t* c = count.data() + size_t(p) * kBuckets;
        size_t sum = 0;
        for (size_t b = 0; b < kBuckets; ++b) {
            const size_t n = c[b];
            c[b] = sum;
            sum += n;
        }
        for (const VoxelTouch& t : touches)
            tmp[c[(packed(t.key) >> (p * kDigitBits)) & (kBuckets - 1)]++] = t;
        touches.swap(tmp);
    }
}

// One Sutherland-Hodgman step: the convex polygon in[0, n) (n <= 11) clipped to the closed
// half-space q[axis] >= bound (@p upper false) or q[axis] <= bound (@p upper true), written to
// out; returns its vertex count, or -1 when every vertex is inside: the step would copy the
// polygon unchanged, so out is left alone.
inline int clipHalfSpace(const glm::dvec3* in, int n, int axis, double bound, bool upper,
                         glm::dvec3* out) {
    bool inside[12];
    int count = 0;
    for (int i = 0; i < n; ++i) {
        inside[i] = upper ? in[i][axis] <= bound : in[i][axis] >= bound;
        count += inside[i];
    }
    if (count == n) return -1;
    if (count == 0) return 0;
    int m = 0;
    for (int i = 0; i < n; ++i) {
        const int j = i + 1 == n ? 0 : i + 1;
        const glm::dvec3& P = in[i];
        const glm::dvec3& Q = in[j];
        if (inside[i]) out[m++] = P;
        if (inside[i] != inside[j]) {
            const double t = (bound - P[axis]) / (Q[axis] - P[axis]);
            glm::dvec3 X = P + t * (Q - P);
            X[axis] = bound;
            out[m++] = X;
        }
    }
    return m;
}

// The polygon in[0, n) clipped to the slab lo <= q[axis] <= hi; returns the pointer to the
// result (in or out) and its vertex count in n.
inline const glm::dvec3* clipSlab(const glm::dvec3* in, int& n, int axis, double lo, double hi,
                                  glm::dvec3* out, glm::dvec3* tmp) {
    const glm::dvec3* cur = in;
    int m = clipHalfSpace(cur, n, axis, lo, false, tmp);
    if (m >= 0) {
        n = m;
        cur = tmp;
    }
    if (n == 0) return cur;
    m = clipHalfSpace(cur, n, axis, hi, true, out);
    if (m >= 0) {
        n = m;
        cur = out;
    }
    return cur;
}

// The triangle (world space) clipped to the closed box: Sutherland-Hodgman against the six
// slabs (<= 9 vertices), in one of the two buffers; returns it, its vertex count in n.
const glm::dvec3* clipTriangleToBox(const glm::dvec3 tri[3], const double lo[3], const double hi[3],
                                    glm::dvec3 (&a)[12], glm::dvec3 (&b)[12], int& n) {
    n = 3;
    for (int k = 0; k < 3; ++k) a[k] = tri[k];
    glm::dvec3* in = a;
    glm::dvec3* out = b;
    for (int axis = 0; axis < 3 && n > 0; ++axis)
        for (int s = 0; s < 2 && n > 0; ++s) {
            const int m = clipHalfSpace(in, n, axis, s ? hi[axis] : lo[axis], s != 0, out);
            if (m < 0) continue;  // every vertex inside: unchanged
            n = m;
            std::swap(in, out);
        }
    return in;
}

double polygonArea(const glm::dvec3* poly, int n) {
    if (n < 3) return 0.0;
    glm::dvec3 sum(0.0);
    for (int i = 1; i + 1 < n; ++i) sum += glm::cross(poly[i] - poly[0], poly[i + 1] - poly[0]);
    return 0.5 * glm::length(sum);
}

// Calls f(ijk, poly, n) for every voxel the triangle touches, with the triangle clipped to the
// voxel (clipTriangleToBox); returns the number of exact tests run. A candidate is touched when
// triangleCrossesBoxCertified proves it from a point of that clipped polygon, else when the
// exact CGAL test says so: the same answer as CGAL alone (tri_box.h).
// Candidates: per column along the dominant axis d of the triangle's normal, the voxels whose
// d-range meets the d-range of the triangle's part inside the column (the triangle clipped to
// the column's u and v slabs, index space, widened by kCandidateSlack). That part is convex,
// so every voxel it crosses lies in that range and nearly every candidate is touched; the
// exact test decides.
template <typename F>
size_t forEachTouchedVoxel(const glm::dvec3 tri[3], const GridSpec& grid, F&& f) {
    const double inv = 1.0 / grid.voxelSize;
    glm::dvec3 p[3];  // index space (voxel centres at integers)
    for (int k = 0; k < 3; ++k) p[k] = (tri[k] - grid.origin) * inv;
    const glm::dvec3 lo = glm::min(p[0], glm::min(p[1], p[2]));
    const glm::dvec3 hi = glm::max(p[0], glm::max(p[1], p[2]));
    const glm::dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
    // Dominant axis d: walk columns along the two other axes (u, v).
    int d = 0;
    if (std::abs(n.y) > std::abs(n[d])) d = 1;
    if (std::abs(n.z) > std::abs(n[d])) d = 2;
    const int u = (d + 1) % 3, v = (d + 2) % 3;
    // Closed voxels: coordinate x lies in voxel i when i-0.5 <= x <= i+0.5.
    auto first = [](double x) { return int(std::ceil(x - 0.5 - kCandidateSlack)); };
    auto last = [](double x) { return int(std::floor(x + 0.5 + kCandidateSlack)); };
    double tw[3][3];
    for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 3; ++a) tw[k][a] = tri[k][a];
    size_t tests = 0;
    openvdb::Coord ijk;
    glm::dvec3 stripBuf[2][12], cellBuf[2][12], boxBuf[2][12];
    for (int iu = first(lo[u]); iu <= last(hi[u]); ++iu) {
        int ns = 3;
        const glm::dvec3* strip = clipSlab(p, ns, u, iu - 0.5 - kCandidateSlack,
                                           iu + 0.5 + kCandidateSlack, stripBuf[0], stripBuf[1]);
        if (ns == 0) continue;
        double vlo = strip[0][v], vhi = strip[0][v];
        for (int k = 1; k < ns; ++k) {
            vlo = std::min(vlo, strip[k][v]);
            vhi = std::max(vhi, strip[k][v]);
        }
        for (int iv = first(vlo); iv <= last(vhi); ++iv) {
            int nc = ns;
            const glm::dvec3* cell = clipSlab(strip, nc, v, iv - 0.5 - kCandidateSlack,
                                              iv + 0.5 + kCandidateSlack, cellBuf[0], cellBuf[1]);
            if (nc == 0) continue;
            double dmin = cell[0][d], dmax = cell[0][d];
            for (int k = 1; k < nc; ++k) {
                dmin = std::min(dmin, cell[k][d]);
                dmax = std::max(dmax, cell[k][d]);
            }
            for (int id = first(dmin); id <= last(dmax); ++id) {
                ijk[u] = iu;
                ijk[v] = iv;
                ijk[d] = id;
                double blo[3], bhi[3];
                grid.voxelBox(ijk, blo, bhi);
                ++tests;
                int np = 0;
                const glm::dvec3* poly = clipTriangleToBox(tri, blo, bhi, boxBuf[0], boxBuf[1], np);
                bool hit = false;
                if (np > 0) {
                    glm::dvec3 mean(0.0);
                    for (int k = 0; k < np; ++k) mean += poly[k];
                    mean /= double(np);
                    const double q[3] = {mean.x, mean.y, mean.z};
                    hit = triangleCrossesBoxCertified(tw, blo, bhi, q, d);
                }
                if (hit || triangleIntersectsBox(tw, blo, bhi)) f(ijk, poly, np);
            }
        }
    }
    return tests;
}

}  // namespace

void GridSpec::voxelBox(const openvdb::Coord& ijk, double lo[3], double hi[3]) const {
    for (int a = 0; a < 3; ++a) {
        lo[a] = origin[a] + (ijk[a] - 0.5) * voxelSize;
        hi[a] = origin[a] + (ijk[a] + 0.5) * voxelSize;
    }
}

namespace {
// OpenVDB refuses a scale transform whose determinant is below 3 x its double tolerance
// (math::ScaleMap: |det| < 3e-15, "Non-zero scale values required"): a voxel side below
// ~1.442e-5 world units.
bool tooSmallForOpenVdb(double voxelSize) {
    return voxelSize * voxelSize * voxelSize < 3e-15;
}

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}
}  // namespace

void validate(const VoxelizeOptions& options) {
    if (options.voxelSize && options.resolution)
        throw UsageError(
            VDB_OPT("voxel_size") " excludes " VDB_OPT("resolution") " (give one of them)");
    if (options.voxelSize) {
        const double v = *options.voxelSize;
        if (!(v > 0.0) || !std::isfinite(v))
            throw UsageError(VDB_OPT("voxel_size") ": must be a positive finite number");
        if (tooSmallForOpenVdb(v))
            throw UsageError(VDB_OPT("voxel_size") " " + num(v) +
                             ": below OpenVDB's smallest voxel (~1.45e-5 world units)");
    } else if (options.resolutionOrDefault() < kMinResolution ||
               options.resolutionOrDefault() > kMaxResolution) {
        throw UsageError(VDB_OPT("resolution") ": must be in [" + std::to_string(kMinResolution) +
                         ", " + std::to_string(kMaxResolution) + "], got " +
                         std::to_string(options.resolutionOrDefault()));
    }
}

GridSpec chooseGrid(const Bounds& bounds, const VoxelizeOptions& options,
                    const std::string& scene) {
    GridSpec g;
    const std::string who = scene.empty() ? std::string("the scene") : scene;
    if (bounds.empty()) throw InputError(who + ": scene has no geometry to voxelize");
    const glm::dvec3 ext = bounds.extent();
    const double longest = std::max(ext.x, std::max(ext.y, ext.z));
    g.origin = bounds.lo;
    validate(options);
    if (options.voxelSize) {
        g.voxelSize = *options.voxelSize;
        const double n = std::floor(longest / g.voxelSize) + 1.0;
        if (n > kMaxResolution)
            throw UsageError(VDB_OPT("voxel_size") " " + num(*options.voxelSize) + " gives " +
                             num(n) + " voxels along the longest axis (max " +
                             std::to_string(kMaxResolution) + ")");
        if (n < kMinResolution)
            throw UsageError(VDB_OPT("voxel_size") " " + num(*options.voxelSize) + " gives " +
                             num(n) + " voxel along the longest axis (min " +
                             std::to_string(kMinResolution) + "): " + who + " is " + num(longest) +
                             " world units wide");
        g.resolution = int(n);
    } else {
        if (!(longest > 0.0)) throw InputError(who + ": scene bounding box has zero extent");
        g.resolution = options.resolutionOrDefault();
        g.voxelSize = longest / double(g.resolution - 1);
        if (tooSmallForOpenVdb(g.voxelSize))
            throw InputError(who + ": the scene is " + num(longest) +
                             " world units wide, so at " VDB_OPT("resolution") " " +
                             std::to_string(g.resolution) + " a voxel would be " +
                             num(g.voxelSize) +
                             ", below OpenVDB's smallest (~1.45e-5): scale the scene up "
                             "(a JSON transform \"scale\") or lower " VDB_OPT("resolution"));
    }
    return g;
}

std::vector<openvdb::Coord> voxelsTouchedByTriangle(const glm::dvec3 tri[3], const GridSpec& grid) {
    std::vector<openvdb::Coord> out;
    forEachTouchedVoxel(tri, grid,
                        [&](const openvdb::Coord& c, const glm::dvec3*, int) { out.push_back(c); });
    std::sort(out.begin(), out.end());
    return out;
}

double clippedTriangleArea(const glm::dvec3 tri[3], const double lo[3], const double hi[3]) {
    glm::dvec3 a[12], b[12];
    int n = 0;
    const glm::dvec3* poly = clipTriangleToBox(tri, lo, hi, a, b, n);
    return polygonArea(poly, n);
}

OctreeCache voxelize(const Scene& scene, const VoxelizeOptions& options, VoxelizeStats* stats,
                     std::vector<openvdb::Vec3f>* clusterAlbedo, const ProgressFn& progress,
                     const Interrupter* interrupter) {
    const auto t0 = std::chrono::steady_clock::now();
    const GridSpec grid = chooseGrid(scene.bounds(), options, scene.sourcePath);
    const size_t nt = scene.triangleCount();

    // Progress: the triangle pass counts touched voxels against the surface-area estimate
    // A (|nx| + |ny| + |nz|) / s^2 + 1 per triangle (the area rule of voxel_prediction.h),
    // reported every kProgressStep touches, so one huge wall still moves the bar; clustering
    // counts voxels.
    // Shares of the whole, from two runs on the Cornell box at resolution 768 (14-18 s on a
    // loaded 2-core machine): triangle pass ~50%, sort ~10%, clustering ~12%, building the
    // cache (assign, no progress of its own) 22-36%.
    constexpr uint64_t kUnits = 1000000;
    constexpr double kTrianglePassShare = 0.5, kSortedAt = 0.6, kClusteredAt = 0.72;
    constexpr size_t kProgressStep = 4096;
    double expectedTouches = 0.0;
    if (progress) {
        for (size_t t = 0; t < nt; ++t) {
            const glm::dvec3 n = glm::dvec3(scene.geometricNormal(t));  // |n| = 2 * area
            expectedTouches += 0.5 * (std::abs(n.x) + std::abs(n.y) + std::abs(n.z)) /
                                   (grid.voxelSize * grid.voxelSize) +
                               1.0;
        }
    }
    std::atomic<uint64_t> touchedSoFar{0};
    auto reportTouches = [&](size_t count) {
        if (!progress) return;
        const double f =
            std::min(double(touchedSoFar += count) / std::max(expectedTouches, 1.0), 0.99);
        progress(uint64_t(kTrianglePassShare * f * kUnits), kUnits);
    };

    // Pass 1, parallel over fixed chunks of triangles: (voxel, triangle, area) touches.
    constexpr size_t kChunk = kVoxelizeTriangleChunk;
    const size_t nChunks = (nt + kChunk - 1) / kChunk;
    std::vector<std::vector<VoxelTouch>> chunkTouches(nChunks);
    std::vector<size_t> chunkTests(nChunks, 0), chunkDegenerate(nChunks, 0);
    tbb::parallel_for(size_t(0), nChunks, [&](size_t c) {
        auto& out = chunkTouches[c];
        size_t unreported = 0;
        for (size_t t = c * kChunk; t < std::min(nt, (c + 1) * kChunk); ++t) {
            glm::dvec3 tri[3] = {glm::dvec3(scene.vertex(t, 0)), glm::dvec3(scene.vertex(t, 1)),
                                 glm::dvec3(scene.vertex(t, 2))};
            double tw[3][3];
            for (int k = 0; k < 3; ++k)
                for (int a = 0; a < 3; ++a) tw[k][a] = tri[k][a];
            if (triangleIsDegenerate(tw)) {
                ++chunkDegenerate[c];
                continue;
            }
            chunkTests[c] += forEachTouchedVoxel(
                tri, grid, [&](const openvdb::Coord& ijk, const glm::dvec3* poly, int np) {
                    checkInterrupt(interrupter);  // per voxel: one wall can touch millions of them
                    // The area of clippedTriangleArea(tri, voxel box), from the same clipped
                    // polygon.
                    out.push_back({voxelKey(ijk), uint32_t(t), float(polygonArea(poly, np))});
                    if (++unreported == kProgressStep) {
                        reportTouches(unreported);
                        unreported = 0;
                    }
                });
        }
        reportTouches(unreported);
    });

    if (progress) progress(uint64_t(kTrianglePassShare * kUnits), kUnits);

    size_t total = 0;
    for (auto& v : chunkTouches) total += v.size();
    std::vector<VoxelTouch> touches;
    touches.reserve(total);
    for (auto& v : chunkTouches) {
        touches.insert(touches.end(), v.begin(), v.end());
        std::vector<VoxelTouch>().swap(v);
    }
    sortTouches(touches);

    // Group by voxel.
    std::vector<size_t> groupStart;
    for (size_t i = 0; i < touches.size(); ++i)
        if (i == 0 || touches[i].key != touches[i - 1].key) groupStart.push_back(i);
    const size_t nv = groupStart.size();
    groupStart.push_back(touches.size());

    // Pass 2, parallel over voxels: cluster normals (and, on request, average the albedo of
    // each cluster's triangles by their area in the voxel).
    std::atomic<uint64_t> clustered{0};
    auto reportClustered = [&](size_t count) {
        if (!progress) return;
        const double f = double(clustered += count) / double(std::max<size_t>(nv, 1));
        progress(uint64_t((kSortedAt + (kClusteredAt - kSortedAt) * f) * kUnits), kUnits);
    };
    reportClustered(0);
    // Each fixed chunk of voxels writes its clusters, pieces and albedo into flat arrays of its
    // own (piece indices relative to the chunk). The chunks run in a pipeline whose last stage
    // appends them in voxel order (tree order: sortTouches) to segmented buffers and frees them,
    // so at most a few chunks per thread are held at once, and the result does not depend on the
    // thread count.
    struct VoxelChunk {
        std::vector<Cluster> clusters;
        ClusterPieces pieces;
        std::vector<openvdb::Vec3f> albedo;  // per cluster, when clusterAlbedo is given
    };
    constexpr size_t kVoxelChunk = kVoxelizeVoxelChunk;
    const size_t nvChunks = (nv + kVoxelChunk - 1) / kVoxelChunk;
    std::vector<openvdb::Coord> voxels(nv);
    std::vector<size_t> offsets(nv + 1, 0);  // per voxel its cluster count, then prefix sums
    auto vec3f = [](const glm::dvec3& v) {
        return openvdb::Vec3f(float(v.x), float(v.y), float(v.z));
    };
    auto clusterChunk = [&](size_t chunk, VoxelChunk& out) {
        std::vector<WeightedNormal> normals;
        std::vector<uint32_t> member;
        std::vector<glm::dvec3> sum;
        std::vector<double> weight;
        std::vector<openvdb::Vec3f> albedo;
        std::vector<PieceTriangle> pieceTris;
        std::vector<ClusterSplit> splits;  // pieces (pieces.h), of voxels of two or more triangles
        const size_t gEnd = std::min(nv, (chunk + 1) * kVoxelChunk);
        for (size_t g = chunk * kVoxelChunk; g != gEnd; ++g) {
            checkInterrupt(interrupter);
            const size_t begin = groupStart[g], end = groupStart[g + 1];
            voxels[g] = keyVoxel(touches[begin].key);
            normals.clear();
            for (size_t i = begin; i < end; ++i) {
                const glm::dvec3 n = glm::normalize(scene.geometricNormal(touches[i].tri));
                normals.push_back({n, double(touches[i].area)});
            }
            const std::vector<NormalCluster> voxelClusters = clusterNormals(normals, &member);
            const size_t nc = voxelClusters.size();
            splits.clear();
            if (end - begin >= 2) {
                pieceTris.clear();
                for (size_t i = begin; i < end; ++i) {
                    const uint32_t t = touches[i].tri;
                    PieceTriangle pt;
                    for (int k = 0; k < 3; ++k) pt.v[k] = glm::dvec3(scene.vertex(t, k));
                    pt.normal = normals[i - begin].normal;
                    pt.cluster = member[i - begin];
                    pt.albedo = glm::dvec3(meanAlbedo(scene, scene.triangleMaterial[t]));
                    pieceTris.push_back(pt);
                }
                double lo[3], hi[3];
                grid.voxelBox(voxels[g], lo, hi);
                // A voxel of one cluster uses its split only when it has two pieces or more.
                if (nc >= 2 || maySplit(pieceTris, nc, lo, hi))
                    splits = splitVoxelClusters(pieceTris, nc, lo, hi);
            }
            if (clusterAlbedo) {
                // Each cluster's albedo, averaged over its triangles by their area in the voxel.
                sum.assign(nc, glm::dvec3(0.0));
                weight.assign(nc, 0.0);
                for (size_t i = begin; i < end; ++i) {
                    const VoxelTouch& t = touches[i];
                    // Edge-only touches (zero area) count only when the cluster has no area at all.
                    const double w = std::max(double(t.area), kMinDirectionWeight);
                    const uint32_t c = member[i - begin];
                    // A textured material counts with its texture's mean (over the whole image,
                    // not the part inside this voxel): the display albedo of scene/texture.h.
                    sum[c] += w * glm::dvec3(meanAlbedo(scene, scene.triangleMaterial[t.tri]));
                    weight[c] += w;
                }
                albedo.resize(nc);
                for (size_t c = 0; c < nc; ++c) {
                    const glm::dvec3 a = sum[c] / weight[c];
                    albedo[c] = openvdb::Vec3f(float(a.x), float(a.y), float(a.z));
                }
            }
            const size_t clustersBefore = out.clusters.size();
            const bool many = nc >= 2;
            for (size_t k = 0; k < nc; ++k) {
                const NormalCluster& ncl = voxelClusters[k];
                Cluster c;
                c.normal = vec3f(ncl.normal);
                c.area = float(ncl.weight);
                const ClusterSplit* split = splits.empty() ? nullptr : &splits[k];
                if (split && split->pieces.size() >= 2) {
                    // A split cluster: one cluster per piece, same normal, its own area.
                    PieceGroup pg;
                    pg.first = int32_t(out.clusters.size());
                    pg.count = int32_t(split->pieces.size());
                    pg.planeBegin = int32_t(out.pieces.planes.size());
                    pg.planeCount = int32_t(split->planes.size());
                    pg.pieceBegin = int32_t(out.pieces.masks.size());
                    for (const glm::dvec4& q : split->planes)
                        out.pieces.planes.push_back(
                            openvdb::Vec4f(float(q.x), float(q.y), float(q.z), float(q.w)));
                    for (const VoxelPiece& vp : split->pieces) {
                        Cluster pc = c;
                        pc.area = float(vp.area);
                        out.clusters.push_back(pc);
                        out.pieces.masks.push_back(vp.mask);
                        out.pieces.points.push_back(vec3f(vp.point));
                        if (clusterAlbedo) out.albedo.push_back(vec3f(vp.albedo));
                    }
                    out.pieces.groups.push_back(pg);
                    continue;
                }
                if (many) {
                    // One piece: its site, where the splat's visibility test aims (splat.h).
                    PieceGroup pg;
                    pg.first = int32_t(out.clusters.size());
                    pg.count = 1;
                    pg.planeBegin = int32_t(out.pieces.planes.size());
                    pg.pieceBegin = int32_t(out.pieces.masks.size());
                    out.pieces.masks.push_back(0);
                    out.pieces.points.push_back(
                        split ? vec3f(split->pieces[0].point)
                              : vec3f(glm::dvec3(scene.vertex(touches[begin].tri, 0))));
                    out.pieces.groups.push_back(pg);
                }
                out.clusters.push_back(c);
                if (clusterAlbedo) out.albedo.push_back(albedo[k]);
            }
            offsets[g + 1] = out.clusters.size() - clustersBefore;
        }
        reportClustered(gEnd - chunk * kVoxelChunk);
    };
    SegmentedBuffer<Cluster> clusterBuf;
    SegmentedBuffer<openvdb::Vec3f> albedoBuf;  // per cluster, in the order of clusters
    SegmentedBuffer<PieceGroup> groupBuf;
    SegmentedBuffer<openvdb::Vec4f> planeBuf;
    SegmentedBuffer<uint32_t> maskBuf;
    SegmentedBuffer<openvdb::Vec3f> pointBuf;
    // Appends a chunk's arrays in voxel order, its piece indices made global.
    auto appendChunk = [&](const VoxelChunk& ch) {
        const int32_t clusterBase = int32_t(clusterBuf.size());
        const int32_t planeBase = int32_t(planeBuf.size());
        const int32_t pieceBase = int32_t(maskBuf.size());
        clusterBuf.append(ch.clusters);
        albedoBuf.append(ch.albedo);
        for (PieceGroup pg : ch.pieces.groups) {
            pg.first += clusterBase;
            pg.planeBegin += planeBase;
            pg.pieceBegin += pieceBase;
            groupBuf.append(&pg, 1);
        }
        planeBuf.append(ch.pieces.planes);
        maskBuf.append(ch.pieces.masks);
        pointBuf.append(ch.pieces.points);
    };
    {
        const size_t tokens = size_t(kVoxelizePipelineTokensPerThread) *
                              size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
        size_t next = 0;
        tbb::parallel_pipeline(
            tokens, tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                                   [&](tbb::flow_control& fc) -> size_t {
                                                       if (next == nvChunks) {
                                                           fc.stop();
                                                           return 0;
                                                       }
                                                       return next++;
                                                   }) &
                        tbb::make_filter<size_t, std::shared_ptr<VoxelChunk>>(
                            tbb::filter_mode::parallel,
                            [&](size_t chunk) {
                                auto out = std::make_shared<VoxelChunk>();
                                clusterChunk(chunk, *out);
                                return out;
                            }) &
                        tbb::make_filter<std::shared_ptr<VoxelChunk>, void>(
                            tbb::filter_mode::serial_in_order,
                            [&](const std::shared_ptr<VoxelChunk>& ch) { appendChunk(*ch); }));
    }
    const size_t touchCount = touches.size();
    std::vector<VoxelTouch>().swap(touches);
    std::vector<size_t>().swap(groupStart);
    for (size_t g = 0; g < nv; ++g) offsets[g + 1] += offsets[g];
    VDB_BAKE_CHECK(clusterBuf.size() == offsets[nv], "cluster count");

    // The arrays are in the cache's order already: the cache takes them without a copy.
    OctreeCache cache(grid.voxelSize, openvdb::Vec3d(grid.origin.x, grid.origin.y, grid.origin.z));
    {
        ClusterPieces pieces;
        pieces.groups = groupBuf.release();
        pieces.planes = planeBuf.release();
        pieces.masks = maskBuf.release();
        pieces.points = pointBuf.release();
        cache.assignInTreeOrder(voxels, offsets, clusterBuf.release(), std::move(pieces));
    }
    if (clusterAlbedo) *clusterAlbedo = albedoBuf.release();
    cache.info.voxelSize = grid.voxelSize;
    cache.info.resolution = grid.resolution;
    cache.info.sceneFile = scene.sourcePath;
    cache.info.sceneHash = scene.contentHash();
    cache.info.metersPerUnit = scene.metersPerUnit;
    cache.info.version = kVersion;
    if (progress) progress(kUnits, kUnits);

    if (stats) {
        stats->skippedDegenerate = 0;
        stats->candidates = 0;
        for (size_t c = 0; c < nChunks; ++c) {
            stats->skippedDegenerate += chunkDegenerate[c];
            stats->candidates += chunkTests[c];
        }
        stats->triangles = nt - stats->skippedDegenerate;
        stats->touches = touchCount;
        stats->voxels = cache.voxelCount();
        stats->clusters = cache.clusterCount();
        stats->seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return cache;
}

}  // namespace vdb_bake
