// The photon pass: photons leave the lights, bounce diffusely through the scene under Russian
// roulette, and every surface hit is splatted into the octree texture at once. Photons are never
// stored, so memory does not depend on the photon count.
//
// Pipeline position: scene -> voxels -> **photons** -> cache.
//
// Determinism: photon i draws all its random numbers from Rng(seed, i); photons run in fixed
// batches of kBatchSize by index, and splats accumulate in fixed point (see cache/splat.h). The
// result is bit-identical at any thread count, and bakes of disjoint photon ranges
// [first, last) merge exactly (PhotonAccumulator::merge).
//
// Photon power in the splat: a photon splats its light's power times kSplatPowerScale, a
// constant, not 1/photons; writeIrradiance() divides by the photon count once, at the end. So
// the fixed-point sums of photons [0, N) do not depend on how many photons the bake will trace
// in the end, and a bake that stops after N photons (`--target-error`, photons/photon_rounds.h)
// holds exactly the sums of a bake of N photons.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/cache/splat.h"
#include "vdb_bake/materials/bsdf.h"
#include "vdb_bake/materials/frame.h"
#include "vdb_bake/scene/embree_scene.h"
#include "vdb_bake/scene/lights.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/interrupt.h"
#include "vdb_bake/util/progress_fn.h"
#include "vdb_bake/util/random.h"

#include <algorithm>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

/// How the photon pass sums its splats (cache/splat.h): a copy of the sums per thread, merged at
/// the end (fastest), or one copy shared by all threads with atomic integer adds (the same bits;
/// for caches too large for a copy per thread: 64 bytes per cluster and thread). Automatic:
/// shared when the per-thread copies would take more than a quarter of physical memory.
enum class AccumulatorMode { Auto, PerThread, Shared };
inline constexpr EnumName<AccumulatorMode> kAccumulatorModeNames[] = {
    {AccumulatorMode::Auto, "auto"},
    {AccumulatorMode::PerThread, "per-thread"},
    {AccumulatorMode::Shared, "shared"}};

struct PhotonOptions {
    /// Photons emitted in the whole bake (sets each photon's power); with targetError, the cap.
    uint64_t photons = 1000000;
    double radius = 0.0;  ///< photon footprint radius, world units; 0 = automatic
    int maxDepth = 100;   ///< cap on surface hits per photon; Russian roulette ends most
    uint64_t seed = 1;
    /// Photon index range traced by this call; last == 0 means `photons`.
    uint64_t first = 0, last = 0;
    /// `--target-error`: > 0 traces photons in rounds until the estimated relative error of the
    /// cache falls below it, `photons` at most (photons/photon_rounds.h); 0 = exactly `photons`.
    double targetError = 0.0;
    AccumulatorMode accumulator = AccumulatorMode::Auto;
};

/// "auto" | "per-thread" | "shared" (the `--accumulator` names).
const char* accumulatorModeName(AccumulatorMode mode);
/// Throws UsageError naming `--accumulator` for an unknown name.
AccumulatorMode parseAccumulatorMode(const std::string& name);

/// Whether a photon pass with @p mode over @p clusters clusters on @p threads threads uses one
/// shared accumulator (Auto resolved as in AccumulatorMode's comment).
bool useSharedAccumulator(AccumulatorMode mode, uint64_t clusters, int threads);

/// Power scale of a photon in the splat (photon_tracer.h header): 2^-20, about 1/(the default
/// photon count), so the fixed-point sums keep the precision they had with 1/photons near the
/// default. int64 headroom: sums stay below 2^63 up to ~2^51 / (E / mean E) photons, beyond
/// kMaxPhotons for any cluster under 2000x the scene's mean irradiance.
inline constexpr double kSplatPowerScale = 1.0 / 1048576.0;

/// Photons a kernel should expect to collect when the radius is automatic.
inline constexpr double kPhotonsPerKernel = 50.0;
inline constexpr uint64_t kBatchSize = 1024;
inline constexpr uint64_t kMaxPhotons = uint64_t(1) << 40;

/// Automatic footprint radius (world units): the kernel radius h is chosen so that a disc of
/// radius h holds kPhotonsPerKernel photons when the emitted photons land evenly over the
/// scene's surface area A, h = sqrt(kPhotonsPerKernel * A / (pi * photons)); the footprint
/// radius is h - voxel/2, at least voxel/2 (so h >= one voxel) and at most the grid's side.
double automaticRadius(const OctreeCache& cache, uint64_t photons);

/// Largest photon radius for a grid whose longest side is @p gridSide world units: the side
/// itself. A wider kernel reaches every voxel from every hit (all lighting blurred into one
/// value, at a cost growing as radius^2), and its reach in voxels must stay a small integer.
inline double maxRadius(double gridSide) {
    return gridSide;
}
/// Throws UsageError "--radius R: wider than the grid ..." when @p radius > maxRadius(@p gridSide),
/// and "--radius R: narrower than half a voxel ..." when 0 < @p radius < @p voxelSize / 2 (then the
/// kernel h = radius + voxel/2 is under one voxel and a hit can fall between the voxel records
/// around it: about a fifth of the hits reached none and the cache came out darker; the automatic
/// radius is never below voxel/2). @p voxelSize 0 (a photon map, which has no voxels) skips that.
void checkRadius(double radius, double gridSide, double voxelSize);

/// The error for a --target-error outside (0, 1] (also the CLI's).
inline constexpr const char* kTargetErrorRange =
    VDB_OPT("target_error") ": must be a relative error in (0, 1], e.g. 0.05";

/// Throws UsageError for out-of-range options, naming the flag.
void validate(const PhotonOptions& o);

struct PhotonStats {
    uint64_t emitted = 0;
    uint64_t hits = 0;               ///< photon-surface hits splatted
    uint64_t lostHits = 0;           ///< hits that found no receiving cluster (power lost)
    uint64_t receivers = 0;          ///< cluster updates
    uint64_t visibilityTests = 0;    ///< splat occlusion rays (cache/splat.h, Visibility)
    uint64_t occludedReceivers = 0;  ///< receivers those rays removed
    double radius = 0.0;             ///< footprint radius used, world units
    double kernelRadius = 0.0;       ///< h, world units
    size_t splatThreads = 0;  ///< threads that splatted (each holds an accumulator + hit buffer)
    bool sharedAccumulator = false;  ///< one accumulator shared by the threads (AccumulatorMode)
    double seconds = 0.0;
};

/// Follows photon @p index from its light through the scene and calls
/// onHit(x, ng, travel, power) (world-space point, unit geometric normal, direction of travel,
/// power in W) at every surface hit that keeps irradiance (every Lambert one;
/// Bsdf::keepsIrradiance). A Lambert hit scatters by a cosine-distributed direction under
/// Russian roulette on the albedo, exactly as before materials had other lobes; any other by
/// its BSDF. The one photon path shared by the octree bake and the
/// kd-tree baseline, so both see exactly the same photons.
/// Each photon leaves with its light's power times @p powerScale (the kd-tree baseline and the
/// photon dump: 1/photons; the octree splat: kSplatPowerScale).
template <typename OnHit>
void tracePhotonPath(const EmbreeScene& rt, const LightSet& lights, const PhotonOptions& options,
                     uint64_t index, OnHit&& onHit, float powerScale) {
    const Scene& scene = rt.scene();
    Rng rng(options.seed, index);
    LightSet::Emission e = lights.emit(rng);
    glm::vec3 power = e.power * powerScale;
    glm::vec3 org = e.origin, dir = e.direction;
    for (int depth = 0; depth < options.maxDepth; ++depth) {
        const Hit hit = rt.intersect(org, dir);
        if (!hit.valid()) break;
        const glm::vec3 x = org + hit.t * dir;
        const glm::vec3& ng = rt.normal(hit.triangle);
        const Material& material = scene.materials[scene.triangleMaterial[hit.triangle]];
        if (!material.isLambert()) {
            // Scattered by the full BSDF (materials/bsdf.h) in Importance mode, so light through
            // glass and off metal (caustics) reaches the surfaces that keep irradiance.
            const glm::vec2 mr = surfaceMetallicRoughness(scene, hit.triangle, hit.u, hit.v);
            const Bsdf bsdf(material, surfaceAlbedo(scene, hit.triangle, hit.u, hit.v), mr.x, mr.y);
            if (bsdf.keepsIrradiance()) onHit(x, ng, dir, power);
            const ShadingFrame frame = ShadingFrame::fromNormal(ng);
            const float uLobe = rng.uniform();
            const float u1 = rng.uniform();
            const float u2 = rng.uniform();
            const BsdfSample s = bsdf.sample(frame.toLocal(-dir), uLobe, glm::vec2(u1, u2),
                                             TransportMode::Importance);
            if (!s) break;
            // Russian roulette on the sample's weight (about 1 on average for an energy-keeping
            // BSDF; one sample's may exceed it, and is then kept whole).
            const float q = std::min(1.f, std::max(s.weight.x, std::max(s.weight.y, s.weight.z)));
            if (!(q > 0.f) || rng.uniform() >= q) break;
            power *= s.weight / q;
            dir = glm::normalize(frame.toWorld(s.wi));
            org = x + rt.epsilon() * (s.wi.z > 0.f ? ng : -ng);
            continue;
        }
        onHit(x, ng, dir, power);
        // Russian roulette on the albedo; surviving power is rescaled (unbiased).
        // The albedo at the hit (a textured material's texel; the splat above stays irradiance).
        const glm::vec3 albedo = surfaceAlbedo(scene, hit.triangle, hit.u, hit.v);
        const float q = std::max(albedo.x, std::max(albedo.y, albedo.z));
        if (q <= 0.f || rng.uniform() >= q) break;
        power *= albedo / q;
        const glm::vec3 side = glm::dot(ng, dir) < 0.f ? ng : -ng;  // side it arrived on
        dir = sampleCosineHemisphere(side, rng.uniform(), rng.uniform());
        org = x + rt.epsilon() * side;
    }
}

/// The same with each photon carrying 1/photons of its light's power.
template <typename OnHit>
void tracePhotonPath(const EmbreeScene& rt, const LightSet& lights, const PhotonOptions& options,
                     uint64_t index, OnHit&& onHit) {
    tracePhotonPath(rt, lights, options, index, std::forward<OnHit>(onHit),
                    float(1.0 / double(options.photons)));
}

/// Number of fixed photon batches the range [first, last) of @p o spans.
inline size_t photonBatchCount(const PhotonOptions& o) {
    const uint64_t first = o.first, last = o.last ? o.last : o.photons;
    return size_t((last + kBatchSize - 1) / kBatchSize - first / kBatchSize);
}

/// Calls fn(slot, p0, p1) in parallel for each fixed batch of photon indices [p0, p1) in the
/// range of @p o; slot numbers the batches from 0 (for per-batch outputs kept in order).
/// Throws Interrupted between batches once @p interrupter (optional) fired.
template <typename Fn>
void forEachPhotonBatch(const PhotonOptions& o, Fn&& fn, const Interrupter* interrupter = nullptr) {
    const uint64_t first = o.first, last = o.last ? o.last : o.photons;
    const uint64_t b0 = first / kBatchSize, b1 = (last + kBatchSize - 1) / kBatchSize;
    tbb::parallel_for(b0, b1, [&](uint64_t b) {
        checkInterrupt(interrupter);
        fn(size_t(b - b0), std::max(first, b * kBatchSize), std::min(last, (b + 1) * kBatchSize));
    });
}

class PhotonDump;

/// A surface hit waiting in a splat thread's buffer in tracePhotons(): the Morton key of its
/// voxel pair, then the hit as tracePhotonPath gives it (world-space point, unit geometric
/// normal, direction of travel, power). Each splat thread holds one buffer, reserved for
/// kPendingHits and splatted (sorted by key) whenever it is full: memory independent of the
/// photon count (the memory estimate counts it: pipeline/memory_estimate.cpp).
struct PendingHit {
    uint64_t key;
    glm::vec3 x, ng, dir, power;
};
inline constexpr size_t kPendingHits = size_t(1) << 18;

/// Traces photons [first, last) and returns their accumulated splats (each photon's power
/// scaled by kSplatPowerScale: write them with writeIrradiance). With @p dump, every hit is also
/// offered to it, with power 1/photons (`bake --dump-photons`, photons/photon_dump.h).
PhotonAccumulator tracePhotons(const EmbreeScene& rt, const LightSet& lights,
                               const OctreeCache& cache, const PhotonOptions& options,
                               PhotonStats* stats = nullptr, const ProgressFn& progress = {},
                               PhotonDump* dump = nullptr,
                               const Interrupter* interrupter = nullptr);

/// Writes the irradiance and weights of @p acc, the sums of @p photons photons, into @p cache.
void writeIrradiance(const PhotonAccumulator& acc, uint64_t photons, OctreeCache& cache);

/// Full photon pass into @p cache (the one the bake job and every test run): traces, writes
/// irradiance and weights, records the photon metadata in cache.info. With @p dump every hit is
/// also offered to it; @p interrupter (optional) stops the pass between photon batches.
void bakePhotons(const EmbreeScene& rt, const LightSet& lights, OctreeCache& cache,
                 const PhotonOptions& options, PhotonStats* stats = nullptr,
                 const ProgressFn& progress = {}, PhotonDump* dump = nullptr,
                 const Interrupter* interrupter = nullptr);

/// The same, building the lights and the Embree scene of @p scene first.
void bakePhotons(const Scene& scene, OctreeCache& cache, const PhotonOptions& options,
                 PhotonStats* stats = nullptr, const ProgressFn& progress = {});

}  // namespace vdb_bake
