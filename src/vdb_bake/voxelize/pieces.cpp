#include "vdb_bake/voxelize/pieces.h"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "vdb_bake/cache/cache.h"

namespace vdb_bake {

namespace {

using Poly = std::vector<glm::dvec3>;

// The triangle clipped to the closed box (Sutherland-Hodgman against the six slabs).
Poly clipToBox(const glm::dvec3 tri[3], const double lo[3], const double hi[3]) {
    Poly in(tri, tri + 3), out;
    for (int axis = 0; axis < 3 && !in.empty(); ++axis)
        for (int s = 0; s < 2 && !in.empty(); ++s) {
            const double bound = s ? hi[axis] : lo[axis];
            auto inside = [&](const glm::dvec3& q) {
                return s ? q[axis] <= bound : q[axis] >= bound;
            };
            out.clear();
            for (size_t i = 0; i < in.size(); ++i) {
                const glm::dvec3& P = in[i];
                const glm::dvec3& Q = in[(i + 1) % in.size()];
                const bool pin = inside(P), qin = inside(Q);
                if (pin) out.push_back(P);
                if (pin != qin) {
                    glm::dvec3 X = P + (bound - P[axis]) / (Q[axis] - P[axis]) * (Q - P);
                    X[axis] = bound;
                    out.push_back(X);
                }
            }
            std::swap(in, out);
        }
    return in;
}

// The parts of @p p on the positive (dot(n, x) > w) and the other side of plane (n, w).
void cut(const Poly& p, const glm::dvec4& plane, Poly& pos, Poly& neg) {
    pos.clear();
    neg.clear();
    const glm::dvec3 n(plane);
    auto dist = [&](const glm::dvec3& q) { return glm::dot(n, q) - plane.w; };
    for (size_t i = 0; i < p.size(); ++i) {
        const glm::dvec3& P = p[i];
        const glm::dvec3& Q = p[(i + 1) % p.size()];
        const double dp = dist(P), dq = dist(Q);
        if (dp > 0.0)
            pos.push_back(P);
        else
            neg.push_back(P);
        if ((dp > 0.0) != (dq > 0.0)) {
            const glm::dvec3 X = P + dp / (dp - dq) * (Q - P);
            pos.push_back(X);
            neg.push_back(X);
        }
    }
}

double area(const Poly& p, glm::dvec3* centroid = nullptr) {
    if (p.size() < 3) return 0.0;
    glm::dvec3 sum(0.0), c(0.0);
    double total = 0.0;
    for (size_t i = 1; i + 1 < p.size(); ++i) {
        const glm::dvec3 cr = glm::cross(p[i] - p[0], p[i + 1] - p[0]);
        sum += cr;
        const double a = glm::length(cr);
        total += a;
        c += a * (p[0] + p[i] + p[i + 1]) / 3.0;
    }
    if (centroid) *centroid = total > 0.0 ? c / total : p[0];
    return 0.5 * glm::length(sum);
}

bool samePlane(const glm::dvec4& a, const glm::dvec4& b, double tol) {
    const double c = glm::dot(glm::dvec3(a), glm::dvec3(b));
    if (std::abs(c) < 1.0 - 1e-9) return false;
    return std::abs(a.w - (c > 0.0 ? b.w : -b.w)) <= tol;
}

// True when another member triangle, coplanar with triangle @p t, shares the edge p0-p1: a
// quad's diagonal is not an outline.
bool interiorEdge(const std::vector<PieceTriangle>& tris, const std::vector<size_t>& members,
                  size_t t, const glm::dvec3& p0, const glm::dvec3& p1, double tol) {
    const glm::dvec3& n = tris[t].normal;
    const double w = glm::dot(n, tris[t].v[0]);
    auto near = [&](const glm::dvec3& a, const glm::dvec3& b) { return glm::length(a - b) <= tol; };
    for (size_t q : members) {
        if (q == t) continue;
        if (std::abs(glm::dot(n, tris[q].normal)) < 1.0 - 1e-9) continue;
        if (std::abs(glm::dot(n, tris[q].v[0]) - w) > tol) continue;
        int shared = 0;
        for (const glm::dvec3& x : tris[q].v) shared += near(x, p0) || near(x, p1);
        if (shared >= 2) return true;
    }
    return false;
}

// The layer tolerance of splitVoxelClusters: 1e-4 of the voxel side.
double layerTolerance(const double lo[3], const double hi[3]) {
    return 1e-4 * (hi[0] - lo[0]);
}

// Whether triangles @p i and @p k of one cluster are parallel layers, the test of the layer
// loop of splitVoxelClusters (the same expressions, so the same doubles); @p wi is the plane
// offset dot(normal_i, v0_i).
bool parallelLayers(const PieceTriangle& ti, double wi, const PieceTriangle& tk, double tol) {
    if (std::abs(glm::dot(ti.normal, tk.normal)) < 1.0 - 1e-9) return false;
    return !(std::abs(glm::dot(ti.normal, tk.v[0]) - wi) <= tol);
}

}  // namespace

bool maySplit(const std::vector<PieceTriangle>& tris, size_t clusterCount, const double lo[3],
              const double hi[3]) {
    if (clusterCount != 1) return true;
    const double tol = layerTolerance(lo, hi);
    for (size_t a = 0; a < tris.size(); ++a) {
        const double wa = glm::dot(tris[a].normal, tris[a].v[0]);
        for (size_t b = a + 1; b < tris.size(); ++b)
            if (parallelLayers(tris[a], wa, tris[b], tol)) return true;
    }
    return false;
}

std::vector<ClusterSplit> splitVoxelClusters(const std::vector<PieceTriangle>& tris,
                                             size_t clusterCount, const double lo[3],
                                             const double hi[3]) {
    const double s = hi[0] - lo[0];
    const double tol = layerTolerance(lo, hi), minArea = kMinPieceArea * s * s;
    std::vector<Poly> frag(tris.size());
    std::vector<double> fragArea(tris.size());
    std::vector<glm::dvec4> plane(tris.size());
    for (size_t i = 0; i < tris.size(); ++i) {
        frag[i] = clipToBox(tris[i].v, lo, hi);
        fragArea[i] = area(frag[i]);
        plane[i] = glm::dvec4(tris[i].normal, glm::dot(tris[i].normal, tris[i].v[0]));
    }
    std::vector<ClusterSplit> out(clusterCount);
    Poly pos, neg;
    for (size_t c = 0; c < clusterCount; ++c) {
        std::vector<size_t> members;
        for (size_t i = 0; i < tris.size(); ++i)
            if (tris[i].cluster == c) members.push_back(i);
        std::vector<glm::dvec4>& planes = out[c].planes;
        auto addPlane = [&](const glm::dvec4& p) {
            if (int(planes.size()) >= kMaxSeparators) return;
            for (const glm::dvec4& q : planes)
                if (samePlane(p, q, tol)) return;
            planes.push_back(p);
        };
        // Standing geometry of other clusters.
        for (size_t j = 0; j < tris.size(); ++j) {
            if (tris[j].cluster == c || frag[j].empty()) continue;
            bool reaches = false;
            for (size_t i : members) {
                const glm::dvec3 n(plane[i]);
                double lo_ = 1e300, hi_ = -1e300;
                for (const glm::dvec3& q : frag[j]) {
                    const double d = glm::dot(n, q) - plane[i].w;
                    lo_ = std::min(lo_, d);
                    hi_ = std::max(hi_, d);
                }
                if (lo_ <= tol && hi_ >= -tol) {
                    reaches = true;
                    break;
                }
            }
            if (!reaches) continue;
            double ap = 0.0, an = 0.0;
            for (size_t i : members) {
                cut(frag[i], plane[j], pos, neg);
                ap += area(pos);
                an += area(neg);
            }
            if (ap > minArea && an > minArea) addPlane(plane[j]);
        }
        // Parallel layers of this cluster.
        for (size_t a = 0; a < members.size(); ++a)
            for (size_t b = a + 1; b < members.size(); ++b) {
                const size_t i = members[a], k = members[b];
                if (fragArea[i] <= minArea || fragArea[k] <= minArea) continue;
                // maySplit() skips the voxels where this never holds.
                if (!parallelLayers(tris[i], plane[i].w, tris[k], tol)) continue;
                const glm::dvec3 n(plane[i]);
                const double ok = glm::dot(n, tris[k].v[0]);
                addPlane(glm::dvec4(n, 0.5 * (ok + plane[i].w)));
                // Outlines: where one layer ends inside the voxel, the other's area beyond that
                // edge is open on the side facing the first, the rest covered by it; a plane
                // through the edge, perpendicular to the layers, keeps the two apart.
                for (size_t t : {i, k}) {
                    const glm::dvec3* v = tris[t].v;
                    for (int e = 0; e < 3; ++e) {
                        const glm::dvec3 &p0 = v[e], &p1 = v[(e + 1) % 3];
                        if (interiorEdge(tris, members, t, p0, p1, tol)) continue;
                        const glm::dvec3 m = glm::cross(n, p1 - p0);
                        const double len = glm::length(m);
                        if (!(len > 0.0)) continue;
                        const glm::dvec4 edgePlane(m / len, glm::dot(m / len, p0));
                        double ap = 0.0, an = 0.0;
                        for (size_t q : members) {
                            cut(frag[q], edgePlane, pos, neg);
                            ap += area(pos);
                            an += area(neg);
                        }
                        if (ap > minArea && an > minArea) addPlane(edgePlane);
                    }
                }
            }

        // Cut the cluster's area by the planes; one cell per side mask.
        struct Cell {
            uint32_t mask;
            double area, best;
            glm::dvec3 point, albedo;
        };
        std::vector<Cell> cells;
        for (size_t i : members) {
            std::vector<std::pair<Poly, uint32_t>> parts{{frag[i], 0u}};
            for (size_t k = 0; k < planes.size(); ++k) {
                std::vector<std::pair<Poly, uint32_t>> next;
                for (const auto& [p, m] : parts) {
                    cut(p, planes[k], pos, neg);
                    if (pos.size() >= 3) next.push_back({pos, m | (1u << k)});
                    if (neg.size() >= 3) next.push_back({neg, m});
                }
                parts.swap(next);
            }
            for (const auto& part : parts) {
                const Poly& p = part.first;
                const uint32_t m = part.second;  // a named copy: C++17 lambdas cannot capture a
                                                 // structured binding (clang refuses)
                glm::dvec3 centroid;
                const double a = area(p, &centroid);
                auto it = std::find_if(cells.begin(), cells.end(),
                                       [&](const Cell& x) { return x.mask == m; });
                if (it == cells.end()) {
                    cells.push_back({m, 0.0, -1.0, centroid, glm::dvec3(0.0)});
                    it = cells.end() - 1;
                }
                it->area += a;
                it->albedo += a * tris[i].albedo;
                if (a > it->best) {
                    it->best = a;
                    it->point = centroid;
                }
            }
        }
        std::vector<VoxelPiece>& pieces = out[c].pieces;
        for (const Cell& x : cells)
            if (x.area > minArea) pieces.push_back({x.mask, x.area, x.point, x.albedo});
        if (pieces.size() < 2) {
            // Not split: one piece, its point on the cluster's largest clipped triangle.
            planes.clear();
            VoxelPiece one;
            double best = -1.0;
            for (size_t i : members) {
                glm::dvec3 centroid;
                const double a = area(frag[i], &centroid);
                one.area += a;
                one.albedo += a * tris[i].albedo;
                if (a > best && !frag[i].empty()) {
                    best = a;
                    one.point = centroid;
                }
                if (best < 0.0) one.point = tris[i].v[0];
            }
            if (one.area > 0.0)
                one.albedo /= one.area;
            else if (!members.empty())
                one.albedo = tris[members[0]].albedo;
            pieces.assign(1, one);
            continue;
        }
        // Leftover cells join the piece whose mask differs least.
        for (const Cell& x : cells) {
            if (x.area > minArea) continue;
            size_t best = 0;
            int bestBits = 64;
            for (size_t k = 0; k < pieces.size(); ++k) {
                const int bits = __builtin_popcount(pieces[k].mask ^ x.mask);
                if (bits < bestBits) {
                    best = k;
                    bestBits = bits;
                }
            }
            pieces[best].area += x.area;
            pieces[best].albedo += x.albedo;
        }
        for (VoxelPiece& p : pieces) p.albedo /= p.area;
    }
    return out;
}

}  // namespace vdb_bake
