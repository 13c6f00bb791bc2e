// vdb_bake_target_error: does `--target-error`'s estimate track the real error? (issue #17)
//
// Bakes the Cornell box in the rounds `bake --target-error` traces (photons/photon_rounds.h:
// 65536 * 2^k photons, the radius fixed at the automatic radius of 10^6 photons) and, per
// round, prints the estimate e_k next to the measured area-weighted relative RMS error of that
// round's cache against a reference bake of --reference-factor times the last round's photons
// (another seed, so its noise is independent: it adds a factor sqrt(1 + N / N_ref) to the
// measured error, shown corrected in the last column). Finally runs bakePhotonRounds, the code
// `bake` runs, and checks that it reports the same estimates. Not a Google Benchmark program:
// the figure is the agreement, not a time. See docs/BENCHMARKS.md.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench_paths.h"
#include "vdb_bake/photons/photon_rounds.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

using namespace vdb_bake;
using Clock = std::chrono::steady_clock;

namespace {

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The area-weighted relative RMS difference of @p x from @p ref over cluster sides and channels
// (the measure photon_rounds.h estimates), from the written caches.
double relativeRmsError(const OctreeCache& x, const OctreeCache& ref) {
    double d2 = 0.0, r2 = 0.0;
    for (size_t c = 0; c < ref.clusters().size(); ++c) {
        const double a = ref.clusters()[c].area;
        for (int s = 0; s < 2; ++s)
            for (int k = 0; k < 3; ++k) {
                const double xr = ref.clusters()[c].irradiance[s][k];
                const double d = double(x.clusters()[c].irradiance[s][k]) - xr;
                d2 += a * d * d;
                r2 += a * xr * xr;
            }
    }
    return std::sqrt(d2 / r2);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app("vdb_bake_target_error: --target-error's estimate against the measured error");
    int resolution = 256, rounds = 5, factor = 32;
    uint64_t seed = 1, refSeed = 2;
    app.add_option("--resolution", resolution, "Grid resolution")->capture_default_str()->check(CLI::Range(8, 1024));
    app.add_option("--rounds", rounds, "Rounds (the last traces 65536 * 2^(rounds-1) photons)")
        ->capture_default_str()
        ->check(CLI::Range(2, 10));
    app.add_option("--reference-factor", factor, "Reference photons / last round's photons")
        ->capture_default_str()
        ->check(CLI::Range(2, 256));
    app.add_option("--seed", seed, "Seed of the rounds")->capture_default_str();
    app.add_option("--reference-seed", refSeed, "Seed of the reference bake")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    try {
        const Scene scene = loadScene(benchCornellScenePath());
        const LightSet lights(scene);
        const EmbreeScene rt(scene);
        VoxelizeOptions vo;
        vo.resolution = resolution;
        const OctreeCache proto = voxelize(scene, vo);
        PhotonOptions po;
        po.seed = seed;
        po.radius = automaticRadius(proto, kTargetErrorRadiusPhotons);
        const uint64_t last = roundEnd(rounds - 1, uint64_t(1) << 40);
        po.photons = last;

        std::printf("Cornell box, resolution %d: %zu clusters, radius %.4g world units (automatic "
                    "for 1e6 photons), seed %llu\n",
                    resolution, proto.clusterCount(), po.radius, (unsigned long long)seed);
        PhotonOptions ref = po;
        ref.seed = refSeed;
        ref.photons = last * uint64_t(factor);
        auto t = Clock::now();
        OctreeCache reference = voxelize(scene, vo);
        bakePhotons(rt, lights, reference, ref);
        const double refSeconds = since(t);
        std::printf("reference: %llu photons (seed %llu), %.1fs\n\n",
                    (unsigned long long)ref.photons, (unsigned long long)refSeed, refSeconds);

        std::printf("| round | photons | estimate e_k | measured error vs reference | measured / "
                    "sqrt(1 + N/N_ref) | estimate / corrected |\n");
        std::printf("|---:|---:|---:|---:|---:|---:|\n");
        PhotonAccumulator sums(0, 1.0, 1.0);
        std::vector<double> estimates;
        uint64_t done = 0;
        for (int k = 0; k < rounds; ++k) {
            const uint64_t end = roundEnd(k, last);
            po.first = done;
            po.last = end;
            PhotonAccumulator added = tracePhotons(rt, lights, proto, po);
            double e = -1.0;
            if (k == 0) {
                sums = std::move(added);
            } else {
                e = roundErrorEstimate(proto, sums, done, added, end);
                sums.merge(added);
            }
            estimates.push_back(e);
            done = end;
            OctreeCache cache = voxelize(scene, vo);
            writeIrradiance(sums, end, cache);
            const double measured = relativeRmsError(cache, reference);
            const double corrected = measured / std::sqrt(1.0 + double(end) / double(ref.photons));
            if (e < 0.0)
                std::printf("| %d | %llu | — | %.4f | %.4f | — |\n", k + 1,
                            (unsigned long long)end, measured, corrected);
            else
                std::printf("| %d | %llu | %.4f | %.4f | %.4f | %.3f |\n", k + 1,
                            (unsigned long long)end, e, measured, corrected, e / corrected);
        }

        // The code `bake --target-error` runs reports the same estimates.
        OctreeCache viaRounds = voxelize(scene, vo);
        PhotonOptions pr = po;
        pr.first = pr.last = 0;
        pr.photons = last;
        pr.targetError = 1e-9;  // never reached: all rounds
        const PhotonRoundsResult rr = bakePhotonRounds(rt, lights, viaRounds, pr);
        bool same = rr.rounds.size() == estimates.size();
        for (size_t k = 0; same && k < estimates.size(); ++k)
            same = rr.rounds[k].errorEstimate == estimates[k];
        std::printf("\nbakePhotonRounds (the bake's code) reports the same estimates: %s\n",
                    same ? "yes" : "NO");
        return same ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_target_error: error: %s\n", e.what());
        return 1;
    }
}
