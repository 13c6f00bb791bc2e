#include "vdb_bake/photons/photon_rounds.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "vdb_bake/util/error.h"

namespace vdb_bake {

uint64_t roundEnd(int k, uint64_t cap) {
    // kFirstRoundPhotons * 2^k, saturating long before 2^64.
    if (k >= 40) return cap;
    return std::min(cap, kFirstRoundPhotons << k);
}

double roundErrorEstimate(const OctreeCache& cache, const PhotonAccumulator& before,
                          uint64_t nBefore, const PhotonAccumulator& added, uint64_t nAfter) {
    VDB_BAKE_CHECK(before.clusters() == cache.clusterCount() &&
                       added.clusters() == cache.clusterCount() && nAfter > nBefore && nBefore > 0,
                   "round estimate: accumulators of another cache or an empty round");
    // In fixed-point units (the quanta and the power scale cancel in the ratio): the cache
    // before is S / nBefore, after (S + A) / nAfter.
    const double invBefore = 1.0 / double(nBefore), invAfter = 1.0 / double(nAfter);
    const auto& cl = cache.clusters();
    double change = 0.0, level = 0.0;
    for (size_t c = 0; c < cl.size(); ++c) {
        const double a = cl[c].area;
        if (!(a > 0.0)) continue;
        const int64_t* s = before.sums(c);
        const int64_t* n = added.sums(c);
        double dc = 0.0, lc = 0.0;
        for (int i = 0; i < 6; ++i) {  // irradiance front rgb, back rgb
            const double x0 = double(s[i]) * invBefore;
            const double x1 = (double(s[i]) + double(n[i])) * invAfter;
            dc += (x1 - x0) * (x1 - x0);
            lc += x1 * x1;
        }
        change += a * dc;
        level += a * lc;
    }
    // noise = sum a Var(X_k) ~ (nBefore / m) * change; E[level] = sum a mu^2 + noise, so the
    // squared relative error against the expectation mu is noise / (level - noise).
    const double noise = double(nBefore) / double(nAfter - nBefore) * change;
    if (!(level > noise)) return std::numeric_limits<double>::infinity();
    return std::sqrt(noise / (level - noise));
}

PhotonRoundsResult bakePhotonRounds(const EmbreeScene& rt, const LightSet& lights,
                                    OctreeCache& cache, const PhotonOptions& options,
                                    PhotonStats* stats, const ProgressFn& progress,
                                    const std::function<void(const PhotonRound&)>& onRound,
                                    const Interrupter* interrupter) {
    validate(options);
    VDB_BAKE_CHECK(options.targetError > 0.0 && options.radius > 0.0 && options.first == 0 &&
                       options.last == 0,
                   "photon rounds need a target error, a fixed radius and the whole photon range");
    const auto t0 = std::chrono::steady_clock::now();
    const uint64_t cap = options.photons;
    PhotonRoundsResult r;
    PhotonStats total;
    // The sums of all rounds so far; each round's sums are compared with them, then added.
    PhotonAccumulator sums(0, 1.0, 1.0);
    for (int k = 0;; ++k) {
        const uint64_t first = r.photons, last = roundEnd(k, cap);
        PhotonOptions po = options;
        po.first = first;
        po.last = last;
        PhotonStats st;
        const auto tr = std::chrono::steady_clock::now();
        ProgressFn roundProgress;
        if (progress) roundProgress = [&](uint64_t done, uint64_t) { progress(first + done, cap); };
        PhotonAccumulator added =
            tracePhotons(rt, lights, cache, po, &st, roundProgress, nullptr, interrupter);
        PhotonRound round;
        round.photons = last;
        if (k == 0) {
            sums = std::move(added);
        } else {
            round.errorEstimate = roundErrorEstimate(cache, sums, first, added, last);
            sums.merge(added);
        }
        round.seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - tr).count();
        r.photons = last;
        r.rounds.push_back(round);
        total.emitted += st.emitted;
        total.hits += st.hits;
        total.lostHits += st.lostHits;
        total.receivers += st.receivers;
        total.radius = st.radius;
        total.kernelRadius = st.kernelRadius;
        total.splatThreads = std::max(total.splatThreads, st.splatThreads);
        total.sharedAccumulator = total.sharedAccumulator || st.sharedAccumulator;
        if (onRound) onRound(round);
        r.converged = round.errorEstimate >= 0.0 && round.errorEstimate <= options.targetError;
        if (r.converged || last >= cap) break;
    }
    writeIrradiance(sums, r.photons, cache);
    cache.info.photons = r.photons;
    cache.info.radius = total.radius;
    cache.info.seed = options.seed;
    cache.info.maxDepth = options.maxDepth;
    total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (stats) *stats = total;
    return r;
}

}  // namespace vdb_bake
