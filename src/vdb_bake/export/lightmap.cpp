#include "vdb_bake/export/lightmap.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "vdb_bake/export/mesh_light.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

void validate(const LightmapOptions& o) {
    if (o.size && !(*o.size >= LightmapOptions::kMinSize && *o.size <= LightmapOptions::kMaxSize))
        throw UsageError(std::string(VDB_OPT("lightmap_size") " ") + std::to_string(*o.size) +
                         ": must be in [" + std::to_string(LightmapOptions::kMinSize) + ", " +
                         std::to_string(LightmapOptions::kMaxSize) + "] texels per side");
    if (o.padding < 0) throw UsageError("lightmap padding: must be >= 0 texels");
}

bool isLightmapped(const Scene& scene, size_t tri) {
    return tri < scene.triangleLightmapObject.size() &&
           scene.triangleLightmapObject[tri] != Scene::kNoLightmap &&
           !scene.materials[scene.triangleMaterial[tri]].isEmissive();
}

namespace {

// Chart texels strictly inside two triangles beyond this fraction of the chart texels refuse the
// object (lightmap.h).
constexpr double kMaxOverlap = 0.01;
// A texel centre is inside a triangle when no barycentric weight is below -kInsideSlack (so a
// centre on a shared edge is claimed, by the first triangle), strictly inside when every
// weight exceeds kStrictlyInside.
constexpr double kInsideSlack = 1e-7, kStrictlyInside = 1e-3;
// UVs this far outside [0, 1] are still taken as on its edge.
constexpr float kUvSlack = 1e-3f;

double cross2(const glm::dvec2& a, const glm::dvec2& b) {
    return a.x * b.y - a.y * b.x;
}

std::string refusal(const Scene& scene, const std::string& object, const std::string& what) {
    return scene.sourcePath + ": object '" + object + "': " + what +
           "; export it with " VDB_OPT("no_lightmap") " for vertex colours";
}

}  // namespace

std::vector<Lightmap> bakeLightmaps(const Scene& scene, const IrradianceSource& source,
                                    float voxelSize, const LightmapOptions& options,
                                    LightmapStats* stats, const Interrupter* interrupter) {
    validate(options);
    LightmapStats st;
    std::vector<std::vector<uint32_t>> trisOf(scene.lightmapObjects.size());
    std::vector<uint32_t> lit;  // every lightmapped triangle, in order
    for (size_t t = 0; t < scene.triangles.size(); ++t)
        if (isLightmapped(scene, t)) {
            trisOf[scene.triangleLightmapObject[t]].push_back(uint32_t(t));
            lit.push_back(uint32_t(t));
        }
    st.triangles = lit.size();

    // The side each triangle's light is read on, as a vertex-coloured mesh's (mesh_light.h).
    std::vector<uint8_t> back(scene.triangles.size(), 0);
    if (!lit.empty()) {
        std::vector<std::array<uint32_t, 3>> tris;
        tris.reserve(lit.size());
        for (uint32_t t : lit) tris.push_back(scene.triangles[t]);
        MeshLightOptions side;
        side.refine = false;
        side.minEdge = voxelSize;
        MeshLightStats sideStats;
        const LitMesh m = lightMesh(scene.positions, tris, source, side, &sideStats, interrupter);
        for (size_t i = 0; i < lit.size(); ++i) back[lit[i]] = m.backSide[i];
        st.lookups += sideStats.lookups;
    }
    const float shrink = 0.01f * voxelSize;

    std::vector<Lightmap> maps;
    for (uint32_t object = 0; object < trisOf.size(); ++object) {
        const std::vector<uint32_t>& tris = trisOf[object];
        if (tris.empty()) continue;
        checkInterrupt(interrupter);
        const std::string& name = scene.lightmapObjects[object];
        double worldArea = 0.0, uvArea = 0.0;
        for (uint32_t t : tris) {
            const auto& uv = scene.triangleLightmapUV[t];
            for (const glm::vec2& p : uv) {
                if (!(std::isfinite(p.x) && std::isfinite(p.y)))
                    throw InputError(
                        refusal(scene, name, "a lightmap UV (TEXCOORD_1) is not a finite number"));
                if (p.x < -kUvSlack || p.x > 1.f + kUvSlack || p.y < -kUvSlack ||
                    p.y > 1.f + kUvSlack) {
                    char buf[96];
                    std::snprintf(buf, sizeof buf, "(u %g, v %g)", double(p.x), double(1.f - p.y));
                    throw InputError(refusal(scene, name,
                                             std::string("a lightmap UV (TEXCOORD_1) lies outside "
                                                         "[0, 1] ") +
                                                 buf + ": a lightmap's charts must not wrap"));
                }
            }
            worldArea += 0.5 * glm::length(scene.geometricNormal(t));
            uvArea += 0.5 * std::abs(cross2(glm::dvec2(uv[1] - uv[0]), glm::dvec2(uv[2] - uv[0])));
        }
        if (!(uvArea > 0.0))
            throw InputError(refusal(scene, name, "its lightmap UVs (TEXCOORD_1) cover no area"));
        int size = 0;
        if (options.size) {
            size = *options.size;
        } else {
            const double perSide = std::sqrt(worldArea / uvArea) / (0.5 * double(voxelSize));
            const double capped = std::clamp(perSide, double(LightmapOptions::kMinAutoSize),
                                             double(LightmapOptions::kMaxAutoSize));
            st.sizeCapped += perSide > double(LightmapOptions::kMaxAutoSize);
            size = int(std::ceil(capped / 4.0)) * 4;
        }
        const size_t texels = size_t(size) * size_t(size);

        // Rasterize: each texel centre to the first triangle holding it.
        constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
        std::vector<uint32_t> owner(texels, kNone);
        std::vector<float> margin(texels, 0.f);  // the owner's smallest weight there
        std::vector<uint8_t> overlapped(texels, 0);
        auto texelSpace = [&](const glm::vec2& uv) {
            return glm::dvec2(double(uv.x) * size, (1.0 - double(uv.y)) * size);
        };
        auto weights = [&](uint32_t t, const glm::dvec2& p) {
            const auto& uv = scene.triangleLightmapUV[t];
            const glm::dvec2 a = texelSpace(uv[0]), b = texelSpace(uv[1]), c = texelSpace(uv[2]);
            const double area = cross2(b - a, c - a);
            const double w0 = cross2(c - b, p - b) / area, w1 = cross2(a - c, p - c) / area;
            return glm::dvec3(w0, w1, 1.0 - w0 - w1);
        };
        for (uint32_t t : tris) {
            const auto& uv = scene.triangleLightmapUV[t];
            const glm::dvec2 a = texelSpace(uv[0]), b = texelSpace(uv[1]), c = texelSpace(uv[2]);
            if (cross2(b - a, c - a) == 0.0) continue;  // no UV area: holds no texel
            const glm::dvec2 lo = glm::min(a, glm::min(b, c)), hi = glm::max(a, glm::max(b, c));
            const int x0 = std::max(0, int(std::floor(lo.x - 0.5))),
                      x1 = std::min(size - 1, int(std::ceil(hi.x - 0.5)));
            const int y0 = std::max(0, int(std::floor(lo.y - 0.5))),
                      y1 = std::min(size - 1, int(std::ceil(hi.y - 0.5)));
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) {
                    const glm::dvec3 w = weights(t, glm::dvec2(x + 0.5, y + 0.5));
                    const double m = std::min(w.x, std::min(w.y, w.z));
                    if (m < -kInsideSlack) continue;
                    const size_t i = size_t(y) * size_t(size) + size_t(x);
                    if (owner[i] == kNone) {
                        owner[i] = t;
                        margin[i] = float(m);
                    } else if (m > kStrictlyInside && margin[i] > float(kStrictlyInside)) {
                        overlapped[i] = 1;
                    }
                }
        }
        size_t chart = 0, overlaps = 0;
        for (size_t i = 0; i < texels; ++i) {
            chart += owner[i] != kNone;
            overlaps += overlapped[i];
        }
        if (double(overlaps) > kMaxOverlap * double(chart)) {
            char buf[160];
            std::snprintf(buf, sizeof buf,
                          "its lightmap UVs (TEXCOORD_1) overlap: %zu of %zu texels (%.1f %%) "
                          "lie inside two triangles",
                          overlaps, chart,
                          100.0 * double(overlaps) / double(std::max<size_t>(chart, 1)));
            throw InputError(refusal(scene, name, buf));
        }

        // Padding: texels near a chart take the nearest chart texel's triangle (breadth first,
        // in row order: deterministic).
        std::vector<uint8_t> coverage(texels, 0);
        std::vector<int> distance(texels, -1);
        std::deque<size_t> queue;
        for (size_t i = 0; i < texels; ++i)
            if (owner[i] != kNone) {
                coverage[i] = 1;
                distance[i] = 0;
                queue.push_back(i);
            }
        while (!queue.empty()) {
            const size_t i = queue.front();
            queue.pop_front();
            if (distance[i] >= options.padding) continue;
            const int x = int(i % size_t(size)), y = int(i / size_t(size));
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int nx = x + dx, ny = y + dy;
                    if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= size || ny >= size)
                        continue;
                    const size_t j = size_t(ny) * size_t(size) + size_t(nx);
                    if (distance[j] >= 0) continue;
                    distance[j] = distance[i] + 1;
                    owner[j] = owner[i];
                    coverage[j] = 2;
                    queue.push_back(j);
                }
        }

        // The point of each covered texel: its centre's weights in its triangle (clamped into it
        // for padding), the light there and the albedo.
        std::vector<size_t> where;
        std::vector<glm::vec3> points, normals, bary;
        for (size_t i = 0; i < texels; ++i) {
            if (!coverage[i]) continue;
            const uint32_t t = owner[i];
            glm::dvec3 w = weights(
                t, glm::dvec2(double(i % size_t(size)) + 0.5, double(i / size_t(size)) + 0.5));
            w = glm::max(w, glm::dvec3(0.0));
            w /= w.x + w.y + w.z;
            const glm::vec3 a = scene.vertex(t, 0), b = scene.vertex(t, 1), c = scene.vertex(t, 2);
            glm::vec3 p = float(w.x) * a + float(w.y) * b + float(w.z) * c;
            const glm::vec3 d = (a + b + c) / 3.f - p;
            const float len = glm::length(d);
            if (len > 0.f && shrink > 0.f) p += d * (std::min(shrink, 0.5f * len) / len);
            glm::vec3 n = glm::vec3(glm::normalize(scene.geometricNormal(t)));
            if (back[t]) n = -n;
            where.push_back(i);
            points.push_back(p);
            normals.push_back(n);
            bary.emplace_back(w);
        }
        std::vector<glm::vec3> light;
        lookupLight(source, points, normals, light, interrupter);
        st.lookups += points.size();

        Lightmap map;
        map.object = object;
        map.name = name;
        map.size = size;
        map.shading.assign(texels, glm::vec3(0.f));
        for (size_t k = 0; k < where.size(); ++k) {
            const size_t i = where[k];
            const glm::vec3 albedo = surfaceAlbedo(scene, owner[i], bary[k].y, bary[k].z);
            map.shading[i] = albedo * light[k];
            if (coverage[i] == 1)
                map.brightestLight = std::max(
                    map.brightestLight, std::max(light[k].r, std::max(light[k].g, light[k].b)));
        }
        map.coverage = std::move(coverage);
        map.triangles = tris;
        for (uint32_t t : tris) map.backSide.push_back(back[t]);
        ++st.objects;
        st.texels += texels;
        st.chartTexels += chart;
        st.paddingTexels += where.size() - chart;
        st.overlappedTexels += overlaps;
        st.largestSize = std::max(st.largestSize, size);
        maps.push_back(std::move(map));
    }
    if (stats) *stats = st;
    return maps;
}

}  // namespace vdb_bake
