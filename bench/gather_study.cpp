// vdb_bake_gather_study: which split of primary samples, gather rays and light samples gives the
// lowest whole-image error for a frame-time budget, and how bake + render compares with the path
// tracer given the same time (issue #17 part 2). Not a Google Benchmark program: each point is
// one full render, measured against a long path-traced reference.
//
// Method. The scene is baked once with the bake defaults (timed). The reference is two
// independent path-traced images R1, R2 (seeds 1001 and 1002, rendered once and reused from
// --reference-dir); R = (R1 + R2) / 2. The error of an image I is reported as relative RMSE =
// sqrt(mean (I - R)^2 - v) / mean(R) over all RGB values ("whole image") and over the pixels that
// neither show an emitter nor neighbour one ("away from the light"); v = mean (R1 - R2)^2 / 4 is
// the reference's own noise variance (the expectation of (I - R)^2 is the error of I plus
// Var(R), and E (R1 - R2)^2 = 4 Var(R)), so the figure estimates the error against the true
// image, not against a noisy one. Each (gather rays, light samples) pair is timed at 1 spp, then
// rendered at the spp that fills each budget; the time reported is the measured one.
// The path tracer at equal time gets the bake + render time of the configuration it is
// compared with. --clock cpu measures process CPU seconds instead of wall seconds (for a shared
// machine; on an idle one CPU = threads x wall).
#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "bench_paths.h"
#include "image_metrics.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/render_job.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/atomic_file.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/version.h"

using namespace vdb_bake;
using json = nlohmann::ordered_json;

namespace {

struct Args {
    std::string scene = benchCornellScenePath();
    int width = 512, height = 512;
    int refSpp = 1024;  // per reference half
    std::string refDir = "out/study";
    std::vector<double> budgets{2.0, 5.0, 12.0};
    std::vector<int> gathers{1, 2, 4, 8, 16, 32, 64};
    std::vector<int> lights{1, 2, 4};
    std::vector<int> ratios{1, 4, 16};  // camera rays per shaded ray (--spp / --shade-spp)
    std::string clock = "wall";
    std::vector<std::string> evaluate;  // "SPPxSHADExGATHERxLIGHT": only these, against path at equal time
    std::string jsonPath;
    bool quick = false;
};

struct Split {
    int spp, shade, gather, light;
};

Split parseSplit(const std::string& s) {
    Split p{};
    char x1 = 0, x2 = 0, x3 = 0, rest = 0;
    if (std::sscanf(s.c_str(), "%d%c%d%c%d%c%d%c", &p.spp, &x1, &p.shade, &x2, &p.gather, &x3, &p.light, &rest) != 7 ||
        x1 != 'x' || x2 != 'x' || x3 != 'x' || p.spp < 1 || p.shade < 1 || p.shade > p.spp || p.gather < 1 ||
        p.light < 1)
        throw UsageError("--evaluate: expected SPPxSHADExGATHERxLIGHT with SHADE <= SPP (e.g. 64x16x4x1), got '" + s +
                         "'");
    return p;
}

double cpuSeconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Timer {
    std::chrono::steady_clock::time_point wall0 = std::chrono::steady_clock::now();
    double cpu0 = cpuSeconds();
    double wall() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); }
    double cpu() const { return cpuSeconds() - cpu0; }
};

struct Timed {
    Image image;
    double wall = 0, cpu = 0;
    double seconds(const std::string& clock) const { return clock == "cpu" ? cpu : wall; }
};

struct Errors {
    double whole = 0, away = 0;
};

class Study {
public:
    Study(const Args& a, const Scene& scene, const BakeJobResult& bake, const Image& r1, const Image& r2)
        : mA(a), mScene(scene), mBake(bake), mRt(scene) {
        mRef = r1;
        for (size_t i = 0; i < mRef.rgb.size(); ++i) mRef.rgb[i] = 0.5f * (r1.rgb[i] + r2.rgb[i]);
        const Camera cam = chooseCamera(CameraSelection{}, scene);
        mMask = emitterPixels(mRt, PinholeCamera(cam, a.width, a.height), a.width, a.height);
        mNoMask.assign(mMask.size(), false);
        // Reference noise variance per RGB value, over all pixels and away from the light.
        auto noise = [&](const std::vector<bool>& masked, double& v, double& mean) {
            double s = 0, m = 0;
            size_t n = 0;
            for (size_t i = 0; i < r1.rgb.size(); ++i) {
                if (masked[i / 3]) continue;
                const double d = double(r1.rgb[i]) - double(r2.rgb[i]);
                s += d * d;
                m += mRef.rgb[i];
                ++n;
            }
            v = s / double(n) / 4.0;
            mean = m / double(n);
        };
        noise(mNoMask, mNoiseWhole, mMeanWhole);
        noise(mMask, mNoiseAway, mMeanAway);
    }

    // Relative RMSE against the true image (reference noise removed), whole and away.
    Errors errors(const Image& img) const {
        auto one = [&](const std::vector<bool>& masked, double noise, double mean) {
            const double raw = relativeRmse(img, mRef, masked) * mean;  // RMS error
            return std::sqrt(std::max(0.0, raw * raw - noise)) / mean;
        };
        return {one(mNoMask, mNoiseWhole, mMeanWhole), one(mMask, mNoiseAway, mMeanAway)};
    }
    // The reference's own relative RMSE (its noise), whole and away.
    Errors referenceNoise() const {
        return {std::sqrt(mNoiseWhole) / mMeanWhole, std::sqrt(mNoiseAway) / mMeanAway};
    }

    Timed render(RenderMode mode, int spp, int shade, int gather, int light, uint64_t seed = 1) const {
        RenderJobOptions o;
        o.render.mode = mode;
        o.render.width = mA.width;
        o.render.height = mA.height;
        o.render.spp = spp;
        o.render.shadeSpp = shade;
        if (mode == RenderMode::Gather) {  // the render job refuses them in the other modes
            o.render.gatherRays = gather;
            o.render.lightSamples = light;
        }
        o.render.seed = seed;
        Timed t;
        const Timer timer;
        RenderJobResult r = mode == RenderMode::Path ? renderJob(mScene, o) : renderJob(mScene, mBake, o);
        t.wall = timer.wall();
        t.cpu = timer.cpu();
        t.image = std::move(r.image);
        return t;
    }

private:
    const Args& mA;
    const Scene& mScene;
    const BakeJobResult& mBake;
    EmbreeScene mRt;
    Image mRef;
    std::vector<bool> mMask, mNoMask;
    double mNoiseWhole = 0, mMeanWhole = 0, mNoiseAway = 0, mMeanAway = 0;
};

bool fileExists(const std::string& p) {
    struct stat st{};
    return ::stat(p.c_str(), &st) == 0;
}

// Reference half @p seed: read from the reference directory, or rendered and written there.
Image referenceHalf(const Args& a, const Scene& scene, uint64_t seed) {
    const std::string path = a.refDir + "/ref_" + std::to_string(a.width) + "x" + std::to_string(a.height) +
                             "_" + std::to_string(a.refSpp) + "spp_seed" + std::to_string(seed) + ".exr";
    if (fileExists(path)) {
        std::fprintf(stderr, "reference: reading %s\n", path.c_str());
        Image img = readImage(path);
        if (img.width != a.width || img.height != a.height) throw UsageError(path + ": not " + std::to_string(a.width) + "x" + std::to_string(a.height));
        return img;
    }
    std::fprintf(stderr, "reference: path tracing %dx%d at %d spp (seed %llu) -> %s\n", a.width, a.height, a.refSpp,
                 (unsigned long long)seed, path.c_str());
    RenderJobOptions o;
    o.render.mode = RenderMode::Path;
    o.render.width = a.width;
    o.render.height = a.height;
    o.render.spp = a.refSpp;
    o.render.shadeSpp = a.refSpp;
    o.render.seed = seed;
    o.outputs = {path};
    return renderJob(scene, o).image;
}

}  // namespace

int main(int argc, char** argv) {
    Args a;
    CLI::App app{"vdb_bake_gather_study: equal-time split of primary samples, gather rays and light samples"};
    app.add_option("--scene", a.scene, "Scene (default: the bundled Cornell box); its first camera");
    app.add_option("--width", a.width, "Image width (default 512, README command 1's)");
    app.add_option("--height", a.height, "Image height (default 512)");
    app.add_option("--ref-spp", a.refSpp, "Samples per pixel of each of the two reference halves (default 1024)");
    app.add_option("--reference-dir", a.refDir, "Where the reference halves are kept and reused (default out/study)");
    app.add_option("--budgets", a.budgets, "Render-time budgets, seconds (default 2,5,12)")->delimiter(',');
    app.add_option("--gather-rays", a.gathers, "Gather ray counts to try (default 1,2,4,8,16,32,64)")->delimiter(',');
    app.add_option("--light-samples", a.lights, "Light sample counts to try (default 1,2,4)")->delimiter(',');
    app.add_option("--ratios", a.ratios, "Camera rays per shaded ray to try, --spp / --shade-spp (default 1,4,16)")
        ->delimiter(',');
    app.add_option("--clock", a.clock, "wall (default) or cpu: process CPU seconds")
        ->check(CLI::IsMember({"wall", "cpu"}));
    app.add_option("--evaluate", a.evaluate,
                   "Instead of the grid: these splits SPPxSHADExGATHERxLIGHT (e.g. 64x16x4x1), each against path "
                   "tracing given its bake + render time")
        ->delimiter(',');
    app.add_option("--json", a.jsonPath, "Also write every point as JSON to this file");
    app.add_flag("--quick", a.quick, "Tiny sizes: checks that everything runs, measures nothing");
    CLI11_PARSE(app, argc, argv);
    if (a.quick) {
        a.width = a.height = 24;
        a.refSpp = 16;
        a.budgets = {0.02};
        a.gathers = {1, 4};
        a.lights = {1};
        a.ratios = {1, 4};
    }
    try {
        if (!a.jsonPath.empty()) checkWritable(a.jsonPath);
        for (double b : a.budgets)
            if (!(b > 0 && b < 1e5)) throw UsageError("--budgets: seconds must be in (0, 1e5)");
        for (int g : a.gathers)
            if (g < 1 || g > 65536) throw UsageError("--gather-rays: counts must be in [1, 65536]");
        for (int l : a.lights)
            if (l < 1 || l > 1024) throw UsageError("--light-samples: counts must be in [1, 1024]");
        for (int r : a.ratios)
            if (r < 1 || r > 1024) throw UsageError("--ratios: must be in [1, 1024]");
        for (const std::string& e : a.evaluate) parseSplit(e);
        if (a.refSpp < 2) throw UsageError("--ref-spp: must be at least 2");
        if (!fileExists(a.refDir)) throw UsageError("--reference-dir: " + a.refDir + " does not exist");
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_gather_study: error: %s\n", e.what());
        return 2;
    }
    try {
        initOpenVdb();
        const Scene scene = loadScene(a.scene);
        json out;
        out["version"] = kVersion;
        out["scene"] = a.scene;
        out["size"] = {a.width, a.height};
        out["clock"] = a.clock;

        // The bake, at the bake defaults (what README command 1 runs).
        BakeJobOptions bo;
        if (a.quick) {
            bo.voxelize.grid.resolution = 32;
            bo.photons.photons = 20000;
        }
        Timer bt;
        const BakeJobResult bake = bakeJob(scene, bo);
        const double bakeWall = bt.wall(), bakeCpu = bt.cpu();
        const double bakeSeconds = a.clock == "cpu" ? bakeCpu : bakeWall;
        std::fprintf(stderr, "bake (defaults): %.3f s wall, %.3f s CPU\n", bakeWall, bakeCpu);
        out["bake"] = {{"wall_s", bakeWall}, {"cpu_s", bakeCpu}, {"photons", bo.photons.photons}};

        const Image r1 = referenceHalf(a, scene, 1001), r2 = referenceHalf(a, scene, 1002);
        const Study study(a, scene, bake, r1, r2);
        const Errors refNoise = study.referenceNoise();
        out["reference"] = {{"spp_per_half", a.refSpp}, {"rel_rmse_whole", refNoise.whole}, {"rel_rmse_away", refNoise.away}};
        std::fprintf(stderr, "reference noise (rel. RMSE of R): whole %.4f, away %.4f\n", refNoise.whole, refNoise.away);

        // Cost of one sample per pixel for every (gather, light) pair.
        struct Point {
            double budget;
            int spp, shade, gather, light;
            double seconds, wall, cpu;
            Errors e;
        };
        std::vector<Point> points;
        json calib = json::array();
        if (a.evaluate.empty())
            for (int r : a.ratios)
                for (int g : a.gathers)
                    for (int l : a.lights) {
                        // Cost of one shaded ray (with its r - 1 emission-only companions) per pixel.
                        const Timed t = study.render(RenderMode::Gather, r, 1, g, l);
                        const double c = std::max(t.seconds(a.clock), 1e-6);
                        calib.push_back({{"ratio", r}, {"gather_rays", g}, {"light_samples", l}, {"seconds_per_shaded_spp", c}});
                        for (double b : a.budgets) {
                            const int shade = std::clamp(int(std::lround(b / c)), 1, (1 << 20) / r);
                            const Timed f = study.render(RenderMode::Gather, shade * r, shade, g, l);
                            const Point p{b, shade * r, shade, g, l, f.seconds(a.clock), f.wall, f.cpu, study.errors(f.image)};
                            std::fprintf(stderr, "budget %6.3g s: spp %5d shaded %4d gather %3d light %d  %7.3f s  whole %.4f  away %.4f\n",
                                         b, p.spp, shade, g, l, p.seconds, p.e.whole, p.e.away);
                            points.push_back(p);
                        }
                    }
        out["calibration"] = calib;

        // Path tracing at spp filling @p seconds (calibrated at a small spp first).
        const double pathCost = std::max(study.render(RenderMode::Path, 4, 4, 1, 1).seconds(a.clock) / 4.0, 1e-6);
        auto pathAt = [&](double seconds) {
            const int spp = std::clamp(int(std::lround(seconds / pathCost)), 1, 1 << 20);
            const Timed f = study.render(RenderMode::Path, spp, spp, 1, 1);
            return std::make_pair(spp, std::make_pair(f.seconds(a.clock), study.errors(f.image)));
        };

        if (!a.evaluate.empty()) {
            std::printf("vdb_bake %s gather study: %s %dx%d, bake %.2f s (%s clock), reference 2 x %d spp path "
                        "(its own rel. RMSE: whole %.4f, away %.4f)\n\n",
                        kVersion, a.scene.c_str(), a.width, a.height, bakeSeconds, a.clock.c_str(), a.refSpp,
                        refNoise.whole, refNoise.away);
            std::printf("  %5s %6s %6s %5s %9s %8s %8s | %9s %6s %8s %8s | %7s %7s\n", "spp", "shaded", "gather", "light",
                        "render s", "whole", "away", "bake+rnd", "path", "whole", "away", "w ratio", "a ratio");
            json evals = json::array();
            for (const std::string& e : a.evaluate) {
                const Split sp = parseSplit(e);
                const Timed f = study.render(RenderMode::Gather, sp.spp, sp.shade, sp.gather, sp.light);
                const Errors er = study.errors(f.image);
                const double total = bakeSeconds + f.seconds(a.clock);
                const auto path = pathAt(total);
                std::printf("  %5d %6d %6d %5d %9.3f %8.4f %8.4f | %9.3f %6d %8.4f %8.4f | %7.2f %7.2f\n", sp.spp,
                            sp.shade, sp.gather, sp.light, f.seconds(a.clock), er.whole, er.away, total, path.first,
                            path.second.second.whole, path.second.second.away,
                            er.whole / path.second.second.whole, er.away / path.second.second.away);
                evals.push_back({{"spp", sp.spp}, {"shade_spp", sp.shade}, {"gather_rays", sp.gather}, {"light_samples", sp.light},
                                 {"render_s", f.seconds(a.clock)}, {"bake_s", bakeSeconds}, {"total_s", total},
                                 {"rel_rmse_whole", er.whole}, {"rel_rmse_away", er.away},
                                 {"path", {{"spp", path.first}, {"seconds", path.second.first},
                                           {"rel_rmse_whole", path.second.second.whole},
                                           {"rel_rmse_away", path.second.second.away}}}});
            }
            out["evaluate"] = evals;
            if (!a.jsonPath.empty()) writeFileAtomic(a.jsonPath, out.dump(2) + "\n");
            return 0;
        }

        json jpoints = json::array();
        for (const Point& p : points)
            jpoints.push_back({{"budget_s", p.budget}, {"spp", p.spp}, {"shade_spp", p.shade}, {"gather_rays", p.gather},
                               {"light_samples", p.light}, {"seconds", p.seconds}, {"wall_s", p.wall},
                               {"cpu_s", p.cpu}, {"rel_rmse_whole", p.e.whole}, {"rel_rmse_away", p.e.away}});
        out["points"] = jpoints;

        std::printf("vdb_bake %s gather study: %s %dx%d, bake %.2f s (%s clock), reference 2 x %d spp path "
                    "(its own rel. RMSE: whole %.4f, away %.4f)\n\n",
                    kVersion, a.scene.c_str(), a.width, a.height, bakeSeconds, a.clock.c_str(), a.refSpp,
                    refNoise.whole, refNoise.away);
        json best = json::array();
        for (double b : a.budgets) {
            std::vector<Point> at;
            for (const Point& p : points)
                if (p.budget == b) at.push_back(p);
            std::sort(at.begin(), at.end(), [](const Point& x, const Point& y) { return x.e.whole < y.e.whole; });
            std::printf("render budget %.3g s — best splits by whole-image error:\n", b);
            std::printf("  %5s %6s %6s %5s %9s %8s %8s\n", "spp", "shaded", "gather", "light", "render s", "whole", "away");
            for (size_t i = 0; i < std::min<size_t>(at.size(), 8); ++i)
                std::printf("  %5d %6d %6d %5d %9.3f %8.4f %8.4f\n", at[i].spp, at[i].shade, at[i].gather, at[i].light,
                            at[i].seconds, at[i].e.whole, at[i].e.away);
            const Point& w = at.back();
            std::printf("  worst: spp %d, %d shaded, %d gather, %d light: whole %.4f\n", w.spp, w.shade, w.gather,
                        w.light, w.e.whole);
            const Point& top = at.front();
            const double total = bakeSeconds + top.seconds;
            const auto path = pathAt(total);
            std::printf("  path tracing given bake + render = %.3f s: spp %d (%.3f s), whole %.4f, away %.4f"
                        " -> gather/path: whole %.2f, away %.2f\n\n",
                        total, path.first, path.second.first, path.second.second.whole, path.second.second.away,
                        top.e.whole / path.second.second.whole, top.e.away / path.second.second.away);
            best.push_back({{"budget_s", b}, {"spp", top.spp}, {"shade_spp", top.shade}, {"gather_rays", top.gather},
                            {"light_samples", top.light}, {"render_s", top.seconds}, {"bake_s", bakeSeconds},
                            {"total_s", total}, {"rel_rmse_whole", top.e.whole}, {"rel_rmse_away", top.e.away},
                            {"path", {{"spp", path.first}, {"seconds", path.second.first},
                                      {"rel_rmse_whole", path.second.second.whole},
                                      {"rel_rmse_away", path.second.second.away}}}});
        }
        out["best"] = best;
        if (!a.jsonPath.empty()) writeFileAtomic(a.jsonPath, out.dump(2) + "\n");
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdb_bake_gather_study: error: %s\n", e.what());
        return 1;
    }
}
