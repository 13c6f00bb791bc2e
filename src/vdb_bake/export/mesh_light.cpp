#include "vdb_bake/export/mesh_light.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include "vdb_bake/util/constants.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void validate(const MeshLightOptions& o) {
    if (o.tolerance && !(std::isfinite(*o.tolerance) && *o.tolerance > 0.f)) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%g", double(*o.tolerance));
        throw UsageError(std::string(VDB_OPT("tolerance") " ") + buf +
                         ": must be a finite number > 0 (a fraction of the light, e.g. 0.05)");
    }
    if (o.maxTriangles && !(*o.maxTriangles >= 1 && *o.maxTriangles <= (int64_t(1) << 31)))
        throw UsageError(std::string(VDB_OPT("max_triangles") " ") +
                         std::to_string(*o.maxTriangles) + ": must be in [1, 2147483648]");
    if (!(std::isfinite(o.minEdge) && o.minEdge >= 0.f))
        throw UsageError("min_edge: must be a finite length >= 0");
}

namespace {

// Lookups per parallel task.
constexpr size_t kChunk = 4096;
// Refinement rounds at most: each halves the split edges, so 2^-30 of the longest edge.
constexpr int kMaxRounds = 30;
// Dark corners are measured against this fraction of the mesh's mean luminance.
constexpr float kDarkFloor = 0.05f;

float luminance(const glm::vec3& c) {
    return 0.2126f * c.r + 0.7152f * c.g + 0.0722f * c.b;
}

// The largest channel difference between the light @p actual and its interpolation @p interp,
// relative to the interpolation's luminance or @p floor, whichever is larger.
float relativeError(const glm::vec3& actual, const glm::vec3& interp, float floor) {
    const glm::vec3 d = glm::abs(actual - interp);
    const float scale = std::max(luminance(interp), floor);
    if (!(scale > 0.f)) return 0.f;
    return std::max(d.r, std::max(d.g, d.b)) / scale;
}

struct Tri {
    uint32_t v[3];
    uint32_t parent;
    glm::vec3 bary[3];
    glm::vec3 corner[3];  // light at the corners
    glm::vec3 mid[3];     // light at the midpoints of edges (0,1), (1,2), (2,0)
    glm::vec3 centre;     // light at the centroid
    bool evaluated = false;
};

// Irradiance at @p count (point, normal) pairs, in parallel chunks (each thread its own lookup).
void lookupIrradiance(const IrradianceSource& source, const openvdb::Vec3f* p,
                      const openvdb::Vec3f* n, openvdb::Vec3f* out, size_t count,
                      const Interrupter* interrupter) {
    tbb::enumerable_thread_specific<std::unique_ptr<IrradianceLookup>> lookups(
        [&] { return source.makeLookup(); });
    const size_t chunks = (count + kChunk - 1) / kChunk;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks, 1),
                      [&](const tbb::blocked_range<size_t>& range) {
                          IrradianceLookup& lookup = *lookups.local();
                          for (size_t c = range.begin(); c != range.end(); ++c) {
                              checkInterrupt(interrupter);
                              const size_t first = c * kChunk;
                              const size_t m = std::min(kChunk, count - first);
                              lookup.lookupBatch(p + first, n + first, out + first, m);
                          }
                      });
}

// Lookups of many (point, normal) pairs at once, in parallel, into given slots.
class Batch {
public:
    explicit Batch(const IrradianceSource& source) : mSource(source) {}
    void add(const glm::vec3& p, const glm::vec3& n, glm::vec3* out) {
        mP.emplace_back(p.x, p.y, p.z);
        mN.emplace_back(n.x, n.y, n.z);
        mOut.push_back(out);
    }
    size_t size() const { return mP.size(); }
    void run(const Interrupter* interrupter) {
        const size_t count = mP.size();
        std::vector<openvdb::Vec3f> result(count);
        lookupIrradiance(mSource, mP.data(), mN.data(), result.data(), count, interrupter);
        for (size_t i = 0; i < count; ++i)
            *mOut[i] = glm::vec3(result[i][0], result[i][1], result[i][2]) * kInvPiF;
        mP.clear();
        mN.clear();
        mOut.clear();
    }

private:
    const IrradianceSource& mSource;
    std::vector<openvdb::Vec3f> mP, mN;
    std::vector<glm::vec3*> mOut;
};

}  // namespace

void lookupLight(const IrradianceSource& source, const std::vector<glm::vec3>& points,
                 const std::vector<glm::vec3>& normals, std::vector<glm::vec3>& light,
                 const Interrupter* interrupter) {
    VDB_BAKE_CHECK(points.size() == normals.size(), "lookupLight: one normal per point");
    const size_t count = points.size();
    std::vector<openvdb::Vec3f> p(count), n(count), result(count);
    for (size_t i = 0; i < count; ++i) {
        p[i] = openvdb::Vec3f(points[i].x, points[i].y, points[i].z);
        n[i] = openvdb::Vec3f(normals[i].x, normals[i].y, normals[i].z);
    }
    lookupIrradiance(source, p.data(), n.data(), result.data(), count, interrupter);
    light.resize(count);
    for (size_t i = 0; i < count; ++i)
        light[i] = glm::vec3(result[i][0], result[i][1], result[i][2]) * kInvPiF;
}

LitMesh lightMesh(const std::vector<glm::vec3>& positions,
                  const std::vector<std::array<uint32_t, 3>>& triangles,
                  const IrradianceSource& source, const MeshLightOptions& options,
                  MeshLightStats* stats, const Interrupter* interrupter,
                  const ProgressFn& progress) {
    validate(options);
    for (size_t i = 0; i < positions.size(); ++i) {
        const glm::vec3& p = positions[i];
        if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
            throw UsageError("positions[" + std::to_string(i) + "]: not finite");
    }
    for (size_t t = 0; t < triangles.size(); ++t)
        for (uint32_t v : triangles[t])
            if (v >= positions.size())
                throw UsageError("triangles[" + std::to_string(t) + "]: vertex " +
                                 std::to_string(v) + " out of range (" +
                                 std::to_string(positions.size()) + " positions)");
    const float tolerance = options.toleranceOrDefault();
    const size_t cap =
        size_t(std::max<int64_t>(options.maxTrianglesOrDefault(), int64_t(triangles.size())));
    MeshLightStats st;
    st.inputTriangles = triangles.size();

    LitMesh out;
    out.positions = positions;
    // Each input triangle's unit normal, centroid and the side its light is read from.
    const size_t inputCount = triangles.size();
    std::vector<glm::vec3> normal(inputCount), centroid(inputCount);
    std::vector<uint8_t> degenerate(inputCount, 0), back(inputCount, 0);
    for (size_t t = 0; t < inputCount; ++t) {
        const glm::vec3 a = positions[triangles[t][0]], b = positions[triangles[t][1]],
                        c = positions[triangles[t][2]];
        const glm::dvec3 n = glm::cross(glm::dvec3(b - a), glm::dvec3(c - a));
        const double len = glm::length(n);
        degenerate[t] = !(len > 0.0);
        normal[t] = degenerate[t] ? glm::vec3(0.f) : glm::vec3(n / len);
        centroid[t] = (a + b + c) / 3.f;
    }
    // A corner's sample is moved towards its input triangle's centroid by a hundredth of a
    // voxel, so a vertex on a voxel face or on another surface (a wall's foot on the floor)
    // reads its own triangle's voxel; the same point of the same input triangle always gives
    // the same sample, so a child's corner reuses its parent's midpoint light exactly.
    const float shrink = options.minEdge > 0.f ? 0.01f * options.minEdge : 0.f;
    auto samplePoint = [&](const glm::vec3& p, uint32_t parent) {
        const glm::vec3 d = centroid[parent] - p;
        const float len = glm::length(d);
        if (!(len > 0.f) || shrink == 0.f) return p;
        return p + d * (std::min(shrink, 0.5f * len) / len);
    };
    auto sampleNormal = [&](uint32_t parent) {
        return back[parent] ? -normal[parent] : normal[parent];
    };

    // Side of each input triangle: the front unless its corners and centre are all black there
    // and not all black behind.
    {
        Batch batch(source);
        std::vector<glm::vec3> front(inputCount * 4), behind(inputCount * 4);
        for (size_t t = 0; t < inputCount; ++t) {
            if (degenerate[t]) continue;
            for (int k = 0; k < 4; ++k) {
                const glm::vec3 p =
                    samplePoint(k < 3 ? positions[triangles[t][k]] : centroid[t], uint32_t(t));
                batch.add(p, normal[t], &front[t * 4 + k]);
                batch.add(p, -normal[t], &behind[t * 4 + k]);
            }
        }
        st.lookups += batch.size();
        batch.run(interrupter);
        for (size_t t = 0; t < inputCount; ++t) {
            if (degenerate[t]) continue;
            bool frontLit = false, backLit = false;
            for (int k = 0; k < 4; ++k) {
                frontLit |= luminance(front[t * 4 + k]) > 0.f;
                backLit |= luminance(behind[t * 4 + k]) > 0.f;
            }
            back[t] = !frontLit && backLit;
            st.backSideTriangles += back[t];
        }
    }

    // Canonical vertex of each input vertex (identical positions welded), so two triangles of
    // one edge split it once even where the importer did not share their vertices.
    std::vector<uint32_t> canon(positions.size());
    {
        std::unordered_map<std::string, uint32_t> seen;
        seen.reserve(positions.size());
        for (size_t i = 0; i < positions.size(); ++i) {
            const std::string key(reinterpret_cast<const char*>(&positions[i]), sizeof(glm::vec3));
            canon[i] = seen.emplace(key, uint32_t(i)).first->second;
        }
    }
    auto edgeKey = [&](uint32_t a, uint32_t b) {
        const uint64_t ca = a < canon.size() ? canon[a] : a, cb = b < canon.size() ? canon[b] : b;
        return ca < cb ? (ca << 32) | cb : (cb << 32) | ca;
    };

    std::vector<Tri> tris(inputCount);
    for (size_t t = 0; t < inputCount; ++t) {
        Tri& tr = tris[t];
        for (int k = 0; k < 3; ++k) {
            tr.v[k] = triangles[t][k];
            tr.bary[k] = glm::vec3(k == 0, k == 1, k == 2);
        }
        tr.parent = uint32_t(t);
    }
    // Corner lights of the input triangles; later triangles inherit theirs.
    {
        Batch batch(source);
        for (size_t t = 0; t < inputCount; ++t) {
            Tri& tr = tris[t];
            for (int k = 0; k < 3; ++k) {
                tr.corner[k] = glm::vec3(0.f);
                if (!degenerate[t])
                    batch.add(samplePoint(positions[tr.v[k]], tr.parent), sampleNormal(tr.parent),
                              &tr.corner[k]);
            }
        }
        st.lookups += batch.size();
        batch.run(interrupter);
    }
    // The dark floor: a fraction of the area-weighted mean luminance of the corners.
    float floor = 0.f;
    {
        double sum = 0.0, area = 0.0;
        for (size_t t = 0; t < inputCount; ++t) {
            if (degenerate[t]) continue;
            const glm::vec3 a = positions[triangles[t][0]], b = positions[triangles[t][1]],
                            c = positions[triangles[t][2]];
            const double w = 0.5 * glm::length(glm::cross(glm::dvec3(b - a), glm::dvec3(c - a)));
            const Tri& tr = tris[t];
            sum += w *
                   (luminance(tr.corner[0]) + luminance(tr.corner[1]) + luminance(tr.corner[2])) /
                   3.0;
            area += w;
        }
        if (area > 0.0) floor = float(kDarkFloor * sum / area);
    }

    auto position = [&](uint32_t v) { return out.positions[v]; };
    auto triError = [&](const Tri& tr, float edgeError[3]) {
        for (int k = 0; k < 3; ++k)
            edgeError[k] =
                relativeError(tr.mid[k], 0.5f * (tr.corner[k] + tr.corner[(k + 1) % 3]), floor);
        const float c =
            relativeError(tr.centre, (tr.corner[0] + tr.corner[1] + tr.corner[2]) / 3.f, floor);
        for (int k = 0; k < 3; ++k) edgeError[k] = std::max(edgeError[k], c);
    };
    const float minEdge = options.minEdge;
    auto splittable = [&](const Tri& tr, int k) {
        return glm::length(position(tr.v[k]) - position(tr.v[(k + 1) % 3])) >= 2.f * minEdge;
    };

    for (int round = 0;; ++round) {
        // Midpoint and centre lights of the triangles made last round.
        Batch batch(source);
        for (Tri& tr : tris) {
            if (tr.evaluated) continue;
            tr.evaluated = true;
            for (int k = 0; k < 3; ++k) tr.mid[k] = glm::vec3(0.f);
            tr.centre = glm::vec3(0.f);
            if (degenerate[tr.parent] || !options.refine) continue;
            const glm::vec3 n = sampleNormal(tr.parent);
            for (int k = 0; k < 3; ++k)
                batch.add(samplePoint(0.5f * (position(tr.v[k]) + position(tr.v[(k + 1) % 3])),
                                      tr.parent),
                          n, &tr.mid[k]);
            batch.add(samplePoint((position(tr.v[0]) + position(tr.v[1]) + position(tr.v[2])) / 3.f,
                                  tr.parent),
                      n, &tr.centre);
        }
        st.lookups += batch.size();
        batch.run(interrupter);
        if (progress) progress(uint64_t(tris.size()), uint64_t(cap));
        if (!options.refine || round == kMaxRounds) break;

        // Edges to split: worst first, while the triangle cap allows. A triangle that splits
        // any edge splits its longest too (Rivara's longest-edge refinement, closed over the
        // neighbours it reaches), so its children never grow thinner than it: bisecting other
        // edges alone made slivers whose midpoints met in float rounding.
        struct Candidate {
            uint64_t key;
            float error;
        };
        std::unordered_map<uint64_t, size_t> index;
        std::vector<Candidate> cand;
        for (const Tri& tr : tris) {
            if (degenerate[tr.parent]) continue;
            float e[3];
            triError(tr, e);
            for (int k = 0; k < 3; ++k) {
                if (!(e[k] > tolerance) || !splittable(tr, k)) continue;
                const uint64_t key = edgeKey(tr.v[k], tr.v[(k + 1) % 3]);
                auto [it, added] = index.emplace(key, cand.size());
                if (added) cand.push_back({key, e[k]});
                cand[it->second].error = std::max(cand[it->second].error, e[k]);
            }
        }
        if (cand.empty()) break;
        std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
            return a.error != b.error ? a.error > b.error : a.key < b.key;
        });
        // The triangles of each edge, and each triangle's longest edge (ties: the first).
        std::unordered_map<uint64_t, std::vector<uint32_t>> trianglesOf;
        std::vector<uint64_t> longest(tris.size());
        for (size_t i = 0; i < tris.size(); ++i) {
            const Tri& tr = tris[i];
            double best = -1.0;
            for (int k = 0; k < 3; ++k) {
                const uint64_t key = edgeKey(tr.v[k], tr.v[(k + 1) % 3]);
                trianglesOf[key].push_back(uint32_t(i));
                const glm::dvec3 d =
                    glm::dvec3(position(tr.v[k])) - glm::dvec3(position(tr.v[(k + 1) % 3]));
                if (glm::dot(d, d) > best) {
                    best = glm::dot(d, d);
                    longest[i] = key;
                }
            }
        }
        // The closure of the first @p n candidates; the triangles it adds.
        std::unordered_map<uint64_t, uint32_t> midpoint;  // chosen edge -> its new vertex
        auto close = [&](size_t n) {
            midpoint.clear();
            std::vector<uint64_t> work;
            for (size_t c = 0; c < n; ++c)
                if (midpoint.emplace(cand[c].key, 0u).second) work.push_back(cand[c].key);
            while (!work.empty()) {
                const uint64_t key = work.back();
                work.pop_back();
                for (uint32_t t : trianglesOf[key])
                    if (midpoint.emplace(longest[t], 0u).second) work.push_back(longest[t]);
            }
            size_t added = 0;
            for (const auto& [key, unused] : midpoint) added += trianglesOf[key].size();
            return added;
        };
        size_t n = cand.size(), count = tris.size() + close(n);
        while (count > cap && n > 0) {
            st.capped = true;
            n /= 2;
            count = tris.size() + close(n);
        }
        if (midpoint.empty()) break;
        ++st.rounds;

        std::vector<Tri> next;
        next.reserve(count);
        auto midVertex = [&](const Tri& tr, int k) -> int64_t {
            auto it = midpoint.find(edgeKey(tr.v[k], tr.v[(k + 1) % 3]));
            if (it == midpoint.end()) return -1;
            if (it->second == 0u) {
                const uint32_t a = tr.v[k], b = tr.v[(k + 1) % 3];
                // From the canonical ends, so both triangles of the edge get the same point.
                const uint32_t ca = a < canon.size() ? canon[a] : a;
                const uint32_t cb = b < canon.size() ? canon[b] : b;
                const uint32_t lo = std::min(ca, cb), hi = std::max(ca, cb);
                it->second = uint32_t(out.positions.size());
                out.positions.push_back(0.5f * (out.positions[lo] + out.positions[hi]));
            }
            return it->second;
        };
        auto child = [&](const Tri& tr, const int idx[3], const uint32_t v[6],
                         const glm::vec3 bary[6], const glm::vec3 light[6]) {
            Tri c;
            c.parent = tr.parent;
            for (int k = 0; k < 3; ++k) {
                c.v[k] = v[idx[k]];
                c.bary[k] = bary[idx[k]];
                c.corner[k] = light[idx[k]];
            }
            next.push_back(c);
        };
        for (const Tri& tr : tris) {
            int64_t m[3];
            int splits = 0;
            for (int k = 0; k < 3; ++k) splits += (m[k] = midVertex(tr, k)) >= 0;
            if (splits == 0) {
                next.push_back(tr);
                continue;
            }
            // Slots 0-2: the corners; 3 + k: the midpoint of edge (k, k+1).
            uint32_t v[6];
            glm::vec3 bary[6], light[6];
            for (int k = 0; k < 3; ++k) {
                v[k] = tr.v[k];
                bary[k] = tr.bary[k];
                light[k] = tr.corner[k];
                v[3 + k] = m[k] >= 0 ? uint32_t(m[k]) : 0u;
                bary[3 + k] = 0.5f * (tr.bary[k] + tr.bary[(k + 1) % 3]);
                light[3 + k] = tr.mid[k];
            }
            if (splits == 3) {
                const int a[3] = {0, 3, 5}, b[3] = {3, 1, 4}, c[3] = {5, 4, 2}, d[3] = {3, 4, 5};
                child(tr, a, v, bary, light);
                child(tr, b, v, bary, light);
                child(tr, c, v, bary, light);
                child(tr, d, v, bary, light);
            } else if (splits == 1) {
                const int k = m[0] >= 0 ? 0 : m[1] >= 0 ? 1 : 2;  // edge (A, B) split at M
                const int A = k, B = (k + 1) % 3, C = (k + 2) % 3, M = 3 + k;
                const int a[3] = {A, M, C}, b[3] = {M, B, C};
                child(tr, a, v, bary, light);
                child(tr, b, v, bary, light);
            } else {
                const int k = m[0] < 0 ? 0 : m[1] < 0 ? 1 : 2;  // edge (A, B) kept whole
                const int A = k, B = (k + 1) % 3, C = (k + 2) % 3;
                const int MBC = 3 + B, MCA = 3 + C;
                const int corner[3] = {MBC, C, MCA};
                child(tr, corner, v, bary, light);
                // The quad A, B, MBC, MCA along the longer split edge's bisector (which is the
                // triangle's longest edge: see the closure above).
                const float dBC = glm::length(position(v[B]) - position(v[C]));
                const float dCA = glm::length(position(v[C]) - position(v[A]));
                if (dBC >= dCA) {
                    const int a[3] = {A, B, MBC}, b[3] = {A, MBC, MCA};
                    child(tr, a, v, bary, light);
                    child(tr, b, v, bary, light);
                } else {
                    const int a[3] = {A, B, MCA}, b[3] = {B, MBC, MCA};
                    child(tr, a, v, bary, light);
                    child(tr, b, v, bary, light);
                }
            }
        }
        tris.swap(next);
    }

    const size_t n = tris.size();
    out.triangles.resize(n);
    out.parent.resize(n);
    out.backSide.resize(n);
    out.barycentric.resize(3 * n);
    out.light.resize(3 * n);
    for (size_t t = 0; t < n; ++t) {
        const Tri& tr = tris[t];
        out.triangles[t] = {tr.v[0], tr.v[1], tr.v[2]};
        out.parent[t] = tr.parent;
        out.backSide[t] = back[tr.parent];
        for (int k = 0; k < 3; ++k) {
            out.barycentric[3 * t + k] = tr.bary[k];
            out.light[3 * t + k] = tr.corner[k];
        }
        if (!degenerate[tr.parent] && options.refine) {
            float e[3];
            triError(tr, e);
            for (float x : e) st.worstError = std::max(st.worstError, double(x));
        }
    }
    st.outputTriangles = n;
    if (stats) *stats = st;
    return out;
}

}  // namespace vdb_bake
