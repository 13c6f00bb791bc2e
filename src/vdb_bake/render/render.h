// Rendering from the cache: the paper's direct visualization, final gather, and a path-traced
// reference that does not use the cache.
//
// Pipeline position: cache -> **image**. Surfaces are two-sided for shading; emission is seen only
// from an emitter's front face. Radiance is in W/(sr m^2). A surface whose material is not
// Lambert shades by its BSDF (materials/bsdf.h):
//  * direct: if rough enough for the cache, the cache with every lobe taken as diffuse
//            (Bsdf::cacheReflectance); else its diffuse layer from the cache, and one ray drawn
//            from its glossy and glass lobes
//            followed through smooth surfaces to one rough enough for the cache (roughness >=
//            kCacheRoughnessThreshold, or Lambert; at most kGlossyDepth), answered there by the
//            cache with every lobe taken as diffuse (Bsdf::cacheReflectance);
//  * gather: light samples through every lobe (the glossy ones weighted against the glossy ray,
//            MIS), the diffuse layer's indirect light by gather rays into the cache, and the
//            glossy ray as in direct mode, light-sampled at the smooth surfaces it meets; a gather
//            ray that meets a surface that is not Lambert takes its cacheReflectance (through
//            glass it is followed);
//  * path:   light samples through the BSDF and bounces by it, the emission and sky a bounce
//            meets weighted against light sampling (MIS).
// Light from point, spot and sun lights that reaches a surface through glass is in the cache
// (photons) but not in what gather and path modes add at the surface seen: a shadow ray stops at
// the glass, and no ray can meet such a light (Cycles' path tracing misses it too).
// A Lambert surface (albedo a) renders exactly as before materials had other lobes:
//  * direct: L = Le + albedo/pi * E_cache(x)                        (one cache query per sample)
//  * gather: L = Le + albedo/pi * (E_direct(x) + mean_j albedo(y_j) * E_cache(y_j)), where
//            E_direct comes from light sampling with shadow rays and y_j are the hits of
//            cosine-distributed gather rays (E_cache(y) already holds all light reaching y, so
//            neither emission nor direct light is counted twice)
//  * path:   unidirectional path tracing with next-event estimation and Russian roulette
// Light sampling (gather's E_direct, path's next-event estimation) covers every light type: area
// and point lights as before, spots with their falloff, a sun (E_perp cos theta) and the sky
// (cosine-distributed directions, pi L per unoccluded sample), their shadow rays unbounded. A
// camera ray that leaves the scene sees the sky's radiance; a gather ray, or a bounce from a
// Lambert surface, that leaves it adds nothing, as light sampling has counted the sky already (a
// bounce from any other surface, or a ray followed through glass, adds it: see above).
// Film: a box filter over each pixel, its spp points from an Owen-scrambled Sobol sequence
// (pixel_sampler.h): unbiased for every spp. Emission seen directly is averaged over all spp
// camera rays, reflected light over the first shadeSpp of them (RenderOptions::shadeSpp).
// Determinism: pixel p's points come from PixelSampler(seed, p) and its shading from Rng(seed, p);
// the image is identical at any thread count.
#pragma once

#include <cstdint>
#include <optional>
#include <functional>
#include <string>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/irradiance_source.h"
#include "vdb_bake/render/camera.h"
#include "vdb_bake/render/image_io.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/progress_fn.h"
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

enum class RenderMode { Direct, Gather, Path };
inline constexpr EnumName<RenderMode> kRenderModeNames[] = {
    {RenderMode::Direct, "direct"}, {RenderMode::Gather, "gather"}, {RenderMode::Path, "path"}};

/// Parses "direct", "gather" or "path"; throws UsageError naming --mode otherwise.
RenderMode parseRenderMode(const std::string& s);
const char* renderModeName(RenderMode m);

inline constexpr int kDefaultGatherRays = 4, kDefaultLightSamples = 1, kDefaultPathDepth = 64;
inline constexpr int kMaxGatherRays = 1 << 16, kMaxLightSamples = 1024;

struct RenderOptions {
    RenderMode mode = RenderMode::Gather;
    int width = 512, height = 512;
    // Defaults from the equal-time study (bench/gather_study, docs/BENCHMARKS.md): many camera
    // rays for the light's edges, a quarter of them shaded, few gather rays and one light
    // sample per shaded ray (64 gather and 16 shadow rays per pixel, all stratified).
    int spp = 64;  ///< camera rays per pixel (box filter, pixel_sampler.h)
    /// Of those, how many are shaded (gather, light samples, path, cache query); the others see
    /// emission only. 0 = automatic (shadedSamples()). Emission is averaged over all spp rays
    /// and reflected light over the shaded ones: both unbiased, and an emitter's edges get spp
    /// rays at the cost of one ray each while the costly shading runs shadeSpp times.
    int shadeSpp = 0;
    // The mode-specific counts: unset is the default; the render job refuses one given to a
    // mode that does not use it.
    std::optional<int> gatherRays;  ///< gather mode: cosine-distributed rays per shaded primary hit
    std::optional<int> lightSamples;  ///< gather mode: shadow rays per shaded primary hit (path
                                      ///< mode: 1 per vertex)
    std::optional<int> maxDepth;      ///< path mode: bounce cap (Russian roulette ends most paths)
    uint64_t seed = 1;                ///< also the seed of a render job's in-memory bake
    int gatherRaysOrDefault() const { return gatherRays.value_or(kDefaultGatherRays); }
    int lightSamplesOrDefault() const { return lightSamples.value_or(kDefaultLightSamples); }
    int maxDepthOrDefault() const { return maxDepth.value_or(kDefaultPathDepth); }
};

/// Camera rays per shaded ray when RenderOptions::shadeSpp is 0 in direct and gather modes
/// (chosen by the equal-time study of bench/gather_study, docs/BENCHMARKS.md).
inline constexpr int kDefaultShadeRatio = 4;

/// The shaded camera rays per pixel @p o asks for: shadeSpp, or when it is 0, all spp in path
/// mode (a path tracer's spp are whole paths) and ceil(spp / kDefaultShadeRatio) otherwise.
inline int shadedSamples(const RenderOptions& o) {
    if (o.shadeSpp > 0) return o.shadeSpp;
    return o.mode == RenderMode::Path ? o.spp
                                      : (o.spp + kDefaultShadeRatio - 1) / kDefaultShadeRatio;
}

/// Throws UsageError naming the flag for out-of-range values.
void validate(const RenderOptions& o);

/// Direct and gather modes: surfaces a glossy (or glass) ray from a primary hit is followed
/// through before the cache answers wherever it is (materials/bsdf.h kCacheRoughnessThreshold
/// says where it answers before that).
inline constexpr int kGlossyDepth = 8;

/// Smallest cosine used for gather footprints (near the horizon the estimate diverges).
inline constexpr float kMinFootprintCosine = 1.f / 16.f;

/// Footprint of a gather ray for MIP lookups: world-space width, at @p distance (world units)
/// along the ray, of the cone it stands for. One of @p gatherRays cosine-distributed rays at
/// cosine @p cosTheta to the normal represents the solid angle 1 / (N pdf) = pi / (N cos theta)
/// (2 pi / N on average); its cross-section is d sqrt(pi / (N cos theta)) wide, with cos theta
/// clamped to >= kMinFootprintCosine. Primary rays use the pixel cone (camera pixelAngle()).
float gatherFootprint(float distance, float cosTheta, int gatherRays);

struct RenderStats {
    uint64_t primaryRays = 0, shadowRays = 0, gatherRays = 0, pathRays = 0;
    uint64_t cacheQueries = 0;
    double cacheQuerySeconds = 0.0;  ///< summed over threads
    /// MIP lookups (sources that use footprints) and the sum of the levels they read.
    uint64_t mipLookups = 0;
    double mipLevelSum = 0.0;
    double mipLevelMean() const { return mipLookups ? mipLevelSum / double(mipLookups) : 0.0; }
    double seconds = 0.0;  ///< wall time
    uint64_t rays() const { return primaryRays + shadowRays + gatherRays + pathRays; }
};

/// Renders one image. @p source may be null only in path mode; @p progress counts image rows.
Image renderImage(const EmbreeScene& rt, const LightSet& lights, const IrradianceSource* source,
                  const PinholeCamera& camera, const RenderOptions& options,
                  RenderStats* stats = nullptr, const ProgressFn& progress = {},
                  const Interrupter* interrupter = nullptr);
/// The same with the octree cache (null only in path mode).
Image renderImage(const EmbreeScene& rt, const LightSet& lights, const OctreeCache* cache,
                  const PinholeCamera& camera, const RenderOptions& options,
                  RenderStats* stats = nullptr, const ProgressFn& progress = {});

}  // namespace vdb_bake
