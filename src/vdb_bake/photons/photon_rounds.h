// The photon pass in rounds (`bake --target-error E`): photons are traced in rounds of fixed,
// doubling counts until the estimated relative error of the cache falls below E, or the photon
// cap (`--photons`) is reached.
//
// Pipeline position: scene -> voxels -> **photons** (rounds of the photon pass) -> cache.
//
// Determinism: round k ends after N_k = min(cap, kFirstRoundPhotons * 2^k) photons; the rounds
// trace the consecutive index ranges [N_{k-1}, N_k) of one bake, and the splat sums do not
// depend on the final count (photon_tracer.h). The photons traced are a function of (seed, E,
// cap), never of time or threads, and a bake stopped after N photons is bit-identical to a
// bake of N photons with the same seed and radius.
//
// The error estimate (docs/USER_GUIDE.md, "--target-error"): X_k is the cache after N_k photons.
// With M = N_k - N_{k-1} new photons, X_k = (N_{k-1} X_{k-1} + M Y) / N_k, Y the estimate of the
// new photons alone, independent of X_{k-1}. For photons of per-photon variance s^2,
// Var(X_k - X_{k-1}) = (M / N_{k-1}) Var(X_k). With sums over every cluster side and colour
// channel, a_c the cluster's area,
//     V = (N_{k-1} / M) sum_c a_c |X_k - X_{k-1}|^2    estimates  sum_c a_c Var(X_k),
//     L = sum_c a_c |X_k|^2                             estimates  sum_c a_c mu_c^2 + V,
//     e_k = sqrt(V / (L - V))   (infinite when L <= V)
// estimates the area-weighted relative RMS deviation of X_k from its expectation mu:
// sqrt(sum a E|X_k - mu|^2 / sum a mu^2) -- the noise, not the kernel's bias. With doubling
// rounds N_{k-1} = M and the factor is 1.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "vdb_bake/photons/photon_tracer.h"

namespace vdb_bake {

/// Photons of the first round (64 batches, so a round keeps 64 threads busy).
inline constexpr uint64_t kFirstRoundPhotons = 64 * kBatchSize;

/// Photons traced after round @p k (from 0) of a bake capped at @p cap photons.
uint64_t roundEnd(int k, uint64_t cap);

/// Under --target-error the kernel radius is fixed for every round (the change between rounds
/// must measure noise only, and a radius shrinking with the photon count keeps the noise of the
/// automatic radius constant). An automatic radius is that of a bake of this many photons (the
/// default), whatever the cap.
inline constexpr uint64_t kTargetErrorRadiusPhotons = 1000000;

struct PhotonRound {
    uint64_t photons = 0;       ///< photons traced after this round
    double errorEstimate = -1;  ///< e_k above; < 0 for the first round (nothing to compare)
    double seconds = 0.0;       ///< this round's trace and splat
};

struct PhotonRoundsResult {
    std::vector<PhotonRound> rounds;
    uint64_t photons = 0;    ///< traced in all
    bool converged = false;  ///< the last estimate is <= the target (else the cap was reached)
};

/// e_k above for the sums @p before of @p nBefore photons and @p added of the next @p nAfter -
/// @p nBefore photons (same cache and quanta); infinity when the cache is dark or all noise.
double roundErrorEstimate(const OctreeCache& cache, const PhotonAccumulator& before,
                          uint64_t nBefore, const PhotonAccumulator& added, uint64_t nAfter);

/// Bakes @p cache in rounds until the estimate is <= @p options.targetError or
/// @p options.photons are traced; @p options.radius must be set (> 0). Fills @p stats for all
/// rounds together, calls @p onRound after each round; @p progress counts towards the cap.
/// Records the photons traced in cache.info.
PhotonRoundsResult bakePhotonRounds(const EmbreeScene& rt, const LightSet& lights,
                                    OctreeCache& cache, const PhotonOptions& options,
                                    PhotonStats* stats = nullptr, const ProgressFn& progress = {},
                                    const std::function<void(const PhotonRound&)>& onRound = {},
                                    const Interrupter* interrupter = nullptr);

}  // namespace vdb_bake
