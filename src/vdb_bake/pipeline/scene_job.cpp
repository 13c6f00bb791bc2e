#include "vdb_bake/pipeline/scene_job.h"

#include "vdb_bake/pipeline/job_support.h"
#include "vdb_bake/pipeline/memory_estimate.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/memory_budget.h"

namespace vdb_bake {

Scene loadSceneJob(const std::string& path, const JobContext& context) {
    const detail::JobReport report(context);
    const auto t = std::chrono::steady_clock::now();
    detail::ProgressScope activity(report, "load", 0);
    // The textures' decoded size is known from their headers: checked against --memory-limit
    // (and the machine) before any is decoded.
    Scene scene = loadScene(path, [&](const std::vector<TextureHeader>& headers) {
        const uint64_t bytes = textureDecodeBytes(headers);
        if (!bytes) return;
        const std::string what = "decoding " + std::to_string(headers.size()) + " texture" +
                                 (headers.size() == 1 ? " " + headers[0].file : "s") + ", " +
                                 formatBytes(bytes);
        const uint64_t total = detail::checkBudget(context.memoryLimit, bytes, what);
        detail::reportMemory(report, total, context.memoryLimit, "RSS now + " + what);
    });
    activity.finish();
    report.stage("load", detail::secondsSince(t));
    const Bounds b = scene.bounds();
    size_t emissive = 0;
    for (const auto& m : scene.materials) emissive += m.isEmissive();
    report.detail(
        "scene %s: %zu triangles, %zu materials (%zu emissive), %zu point lights, "
        "%zu cameras, bbox (%.6g, %.6g, %.6g)..(%.6g, %.6g, %.6g), %.6g m per unit",
        path.c_str(), scene.triangleCount(), scene.materials.size(), emissive,
        scene.pointLights.size(), scene.cameras.size(), b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y,
        b.hi.z, scene.metersPerUnit);
    if (!scene.spotLights.empty() || !scene.directionalLights.empty() ||
        scene.environment.present())
        report.detail("scene %s: %zu spot lights, %zu directional lights, %s", path.c_str(),
                      scene.spotLights.size(), scene.directionalLights.size(),
                      scene.environment.present() ? "an environment" : "no environment");
    if (!scene.areaLights.empty())
        report.detail("scene %s: %zu area lights", path.c_str(), scene.areaLights.size());
    for (const std::string& note : scene.importNotes) report.warning(note);
    // Degenerate (zero-area) triangles are dropped at import, not fatal; say how many.
    if (scene.skippedDegenerate)
        report.warning(scene.sourcePath + ": " + std::to_string(scene.skippedDegenerate) +
                       " degenerate (zero-area) triangle" +
                       (scene.skippedDegenerate == 1 ? "" : "s") + " skipped");
    return scene;
}

}  // namespace vdb_bake
