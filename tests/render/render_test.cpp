// Renderer physics and conventions: furnace, camera handedness, image I/O, gather vs path.
#include "vdb_bake/render/render.h"
#include "vdb_bake/cache/octree_source.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "test_util.h"
#include "vdb_bake/cache/mip.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/scene/import.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

using test::addQuad;

// Closed box [0,1]^3 whose walls face inward, all of albedo a and emitted radiance Le.
Scene furnace(float a, float le) {
    Scene s;
    s.materials.push_back(Material{"wall", glm::vec3(a), glm::vec3(le)});
    const glm::vec3 p[8] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                            {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
    // Outward-CCW quads of the cube, reversed so the front faces point into the box.
    const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                         {2, 3, 7, 6}, {0, 4, 7, 3}, {1, 2, 6, 5}};
    for (const auto& f : q) addQuad(s, p[f[3]], p[f[2]], p[f[1]], p[f[0]], 0);
    s.sourcePath = "furnace";
    return s;
}

OctreeCache bakeScene(const Scene& s, int resolution, uint64_t photons) {
    VoxelizeOptions vo;
    vo.resolution = resolution;
    OctreeCache cache = voxelize(s, vo);
    PhotonOptions po;
    po.photons = photons;
    po.seed = 11;
    bakePhotons(s, cache, po);
    return cache;
}

double meanChannel(const Image& img, int c, int x0 = 0, int x1 = -1) {
    if (x1 < 0) x1 = img.width;
    double sum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = x0; x < x1; ++x) sum += img.rgb[(size_t(y) * img.width + x) * 3 + c];
    return sum / (double(img.height) * (x1 - x0));
}

double meanLuminance(const Image& img) {
    return 0.2126 * meanChannel(img, 0) + 0.7152 * meanChannel(img, 1) + 0.0722 * meanChannel(img, 2);
}

TEST(Render, FurnaceRadianceIsLeOverOneMinusAlbedoInEveryMode) {
    // Inside a closed box of uniform emission Le and albedo a every ray sees Le / (1 - a).
    // Mean over a 48x48 image; tolerance 2% (the photon cache holds ~50 photons per kernel and
    // a direct view averages over ~1000 voxels; path and gather average >10^4 samples).
    const float a = 0.5f, le = 1.f, expected = le / (1 - a);
    Scene s = furnace(a, le);
    OctreeCache cache = bakeScene(s, 64, 1000000);
    EmbreeScene rt(s);
    LightSet lights(s);
    Camera cam;
    cam.eye = glm::vec3(0.5f, 0.45f, 0.55f);
    cam.target = glm::vec3(0.9f, 0.3f, 0.1f);
    cam.fovDegrees = 100.f;
    PinholeCamera camera(cam, 48, 48);
    for (RenderMode mode : {RenderMode::Path, RenderMode::Direct, RenderMode::Gather})
        for (int shade : {0, 2}) {  // every camera ray shaded, or 2 of them (--shade-spp)
            RenderOptions o;
            o.mode = mode;
            o.width = o.height = 48;
            o.spp = mode == RenderMode::Path ? 32 : 4;
            o.shadeSpp = !shade ? o.spp : mode == RenderMode::Path ? 8 : shade;
            o.gatherRays = 16;
            o.lightSamples = 4;  // the light samples the tolerance was set for (heavy-tailed near corners)
            Image img = renderImage(rt, lights, &cache, camera, o);
            std::printf("furnace %s, %d of %d shaded: mean %.4f, expected %.4f\n", renderModeName(mode),
                        o.shadeSpp ? o.shadeSpp : o.spp, o.spp, meanChannel(img, 0), double(expected));
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(meanChannel(img, c), expected, 0.02 * expected) << renderModeName(mode) << " " << shade;
        }
}

Image renderCornell(RenderMode mode, int size, int spp, const OctreeCache* cache, const Scene& s) {
    EmbreeScene rt(s);
    LightSet lights(s);
    PinholeCamera camera(*s.findCamera("main"), size, size);
    RenderOptions o;
    o.mode = mode;
    o.width = o.height = size;
    o.spp = spp;
    o.gatherRays = 32;
    return renderImage(rt, lights, cache, camera, o);
}

TEST(Render, CornellRedWallIsOnTheLeft) {
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = bakeScene(s, 64, 100000);
    Image img = renderCornell(RenderMode::Direct, 64, 1, &cache, s);
    auto redness = [&](int x0, int x1) { return meanChannel(img, 0, x0, x1) - meanChannel(img, 1, x0, x1); };
    EXPECT_GT(redness(0, 8), 0.05);    // leftmost columns: the red wall
    EXPECT_LT(redness(56, 64), -0.02);  // rightmost columns: the green wall
}

TEST(Render, GatherMeanLuminanceMatchesPathTracing) {
    // Integration test: 96x96 Cornell box; path tracing at 256 spp is the reference, gather with
    // the default bake (1e6 photons, resolution 256). Tolerance 5%.
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = bakeScene(s, 256, 1000000);
    const double path = meanLuminance(renderCornell(RenderMode::Path, 96, 256, nullptr, s));
    const double gather = meanLuminance(renderCornell(RenderMode::Gather, 96, 4, &cache, s));
    std::printf("mean luminance: path %.5f, gather %.5f (%.2f%%)\n", path, gather, 100 * (gather / path - 1));
    EXPECT_NEAR(gather, path, 0.05 * path);
}

TEST(Render, SameImageAtOneAndTwoThreads) {
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = bakeScene(s, 48, 50000);
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        return renderCornell(RenderMode::Gather, 32, 2, &cache, s).rgb;
    };
    EXPECT_EQ(run(1), run(2));
}

// Filtered cache lookups (--filter trilinear / mip) in the furnace: irradiance is the same
// everywhere, so every filter and every MIP level must give the analytic Le / (1 - a). Smaller
// than the test above (resolution 32, 2e5 photons, 32x32); tolerance 3% (the mean over ~1000
// pixels of a cache holding ~50 photons per kernel).
TEST(Render, FurnaceIsAnalyticWithTrilinearAndMipFilters) {
    const float a = 0.5f, le = 1.f, expected = le / (1 - a);
    Scene s = furnace(a, le);
    OctreeCache cache = bakeScene(s, 32, 200000);
    buildMipLevels(cache, maxMipLevels(32));
    EmbreeScene rt(s);
    LightSet lights(s);
    Camera cam;
    cam.eye = glm::vec3(0.5f, 0.45f, 0.55f);
    cam.target = glm::vec3(0.9f, 0.3f, 0.1f);
    cam.fovDegrees = 100.f;
    PinholeCamera camera(cam, 32, 32);
    for (CacheFilter f : {CacheFilter::Trilinear, CacheFilter::Mip})
        for (RenderMode mode : {RenderMode::Direct, RenderMode::Gather}) {
            RenderOptions o;
            o.mode = mode;
            o.width = o.height = 32;
            o.spp = 2;
            o.gatherRays = 16;
            o.lightSamples = 4;  // the light samples the tolerance was set for (heavy-tailed near corners)
            o.shadeSpp = o.spp;  // every camera ray shaded, as designed
            OctreeSource source(cache, f);
            Image img = renderImage(rt, lights, &source, camera, o);
            std::printf("furnace %s %s: mean %.4f, expected %.4f\n", renderModeName(mode), cacheFilterName(f),
                        meanChannel(img, 0), double(expected));
            for (int c = 0; c < 3; ++c)
                EXPECT_NEAR(meanChannel(img, c), expected, 0.03 * expected) << renderModeName(mode) << cacheFilterName(f);
        }
    // A bias pushing every lookup to the coarsest level still sees the same irradiance.
    RenderOptions o;
    o.width = o.height = 32;
    o.spp = 1;
    o.gatherRays = 16;
    o.lightSamples = 4;  // the light samples the tolerance was set for (heavy-tailed near corners)
    o.shadeSpp = o.spp;  // every camera ray shaded, as designed
    OctreeSource coarse(cache, CacheFilter::Mip, kMaxMipBias);
    EXPECT_NEAR(meanChannel(renderImage(rt, lights, &coarse, camera, o), 0), expected, 0.03 * expected);
}

// The same gather rays (same seed) answered by the nearest voxel, trilinear and MIP lookups:
// filtering changes where irradiance is read, not how much light there is, so the frame means
// agree. Measured: -0.01% (trilinear) and -2.5% (mip: 16 gather rays have wide footprints that
// read levels 3-4 of this resolution-64 bake, where nearby parallel surfaces blend); the runs are
// deterministic, tolerance 4%.
TEST(Render, FilteredGatherKeepsTheMeanOfTheNearestLookup) {
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = bakeScene(s, 64, 200000);
    buildMipLevels(cache, maxMipLevels(64));
    EmbreeScene rt(s);
    LightSet lights(s);
    PinholeCamera camera(*s.findCamera("main"), 48, 48);
    RenderOptions o;
    o.width = o.height = 48;
    o.spp = 2;
    o.gatherRays = 16;
    o.lightSamples = 4;  // the light samples the tolerance was set for (heavy-tailed near corners)
    o.shadeSpp = o.spp;  // every camera ray shaded, as designed
    auto render = [&](CacheFilter f) {
        OctreeSource source(cache, f);
        return meanLuminance(renderImage(rt, lights, &source, camera, o));
    };
    const double nearest = render(CacheFilter::Nearest), tri = render(CacheFilter::Trilinear), mip = render(CacheFilter::Mip);
    std::printf("Cornell gather mean luminance: nearest %.5f, trilinear %.5f (%+.2f%%), mip %.5f (%+.2f%%)\n",
                nearest, tri, 100 * (tri / nearest - 1), mip, 100 * (mip / nearest - 1));
    EXPECT_NEAR(tri, nearest, 0.04 * nearest);
    EXPECT_NEAR(mip, nearest, 0.04 * nearest);
    EXPECT_NE(mip, nearest);  // the MIP levels were read
}

TEST(Render, MipImageIdenticalAtOneAndTwoThreads) {
    Scene s = loadScene(test::cornellScenePath());
    OctreeCache cache = bakeScene(s, 48, 50000);
    buildMipLevels(cache, 3);
    EmbreeScene rt(s);
    LightSet lights(s);
    PinholeCamera camera(*s.findCamera("main"), 32, 32);
    RenderOptions o;
    o.width = o.height = 32;
    o.spp = 1;
    o.gatherRays = 8;
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        OctreeSource source(cache, CacheFilter::Mip);
        return renderImage(rt, lights, &source, camera, o).rgb;
    };
    EXPECT_EQ(run(1), run(2));
}

// Fraction of the pixel [x, x+1] x [y, y+1] (film pixels, y down) below the film line
// py = A + B px (where py - A - B px >= 0).
double coverageBelow(int x, int y, double A, double B) { return test::squareAreaInHalfPlane(x, y, -B, 1, -A); }

TEST(Render, EmitterEdgeConvergesToTheCoveredFractionForEverySampleCount) {
    // An emitter (Le = 1, albedo 0) filling the film below a straight line py = A + B px, seen
    // head-on by a 90-degree camera at distance 1: film maps affinely onto the plane, so pixel
    // (x, y)'s exact value is the fraction of its square below the line. Path mode needs no
    // cache and, with albedo 0, sees Le on the emitter and 0 elsewhere, so every sample is 0 or 1.
    // For n = 1..64 the mean error over the pixels the edge crosses must be within 4.5 standard
    // errors (bounded by independent sampling's); the old stratified grid put 2 of 32 samples in
    // the bottom sixth of every pixel, so the horizontal edge at a 5/6 offset read 0.0625
    // instead of 1/6 at n = 32.
    const int W = 32;
    for (const auto& ab : {std::pair<double, double>{10.0 + 5.0 / 6.0, 0.0}, {9.3, 0.37}}) {
        // Not a structured binding: clang 14 (the ASan build) cannot capture one in a lambda.
        const double A = ab.first, B = ab.second;
        Scene s;
        s.materials.push_back(Material{"light", glm::vec3(0.f), glm::vec3(1.f)});
        // Film (px, py) -> plane z = 0: X = 2 px / W - 1, Y = 1 - 2 py / W.
        auto lineY = [&](double X) { return float(1.0 - 2.0 * (A + B * (X + 1.0) * W / 2.0) / W); };
        addQuad(s, {-3.f, -9.f, 0.f}, {3.f, -9.f, 0.f}, {3.f, lineY(3.0), 0.f}, {-3.f, lineY(-3.0), 0.f}, 0);
        s.sourcePath = "edge";
        EmbreeScene rt(s);
        LightSet lights(s);
        Camera cam;
        cam.eye = glm::vec3(0.f, 0.f, 1.f);
        cam.target = glm::vec3(0.f);
        cam.fovDegrees = 90.f;
        PinholeCamera camera(cam, W, W);
        for (int n = 1; n <= 128; ++n) {
            RenderOptions o;
            o.mode = RenderMode::Path;
            o.width = o.height = W;
            // n > 64: spp n - 64 with a quarter of them shaded (--shade-spp): the edge is
            // emission, estimated over all camera rays, so it must converge the same way.
            o.spp = n <= 64 ? n : n - 64;
            o.shadeSpp = n > 64 ? std::max(1, o.spp / 4) : o.spp;
            const Image img = renderImage(rt, lights, static_cast<const IrradianceSource*>(nullptr), camera, o);
            double sum = 0, var = 0;
            int edge = 0;
            for (int y = 0; y < W; ++y)
                for (int x = 0; x < W; ++x) {
                    const double c = coverageBelow(x, y, A, B);
                    const double v = img.rgb[(size_t(y) * W + x) * 3];
                    if (c == 0 || c == 1) {
                        ASSERT_EQ(v, c) << "pixel " << x << "," << y << " away from the edge";
                        continue;
                    }
                    sum += v - c;
                    var += c * (1 - c) / o.spp;
                    ++edge;
                }
            ASSERT_GT(edge, W / 2);
            const double bias = sum / edge, se = std::sqrt(var) / edge;
            EXPECT_LT(std::abs(bias), 4.5 * se)
                << "edge py = " << A << " + " << B << " px, spp " << o.spp << ", shaded " << o.shadeSpp;
        }
    }
}

TEST(Render, ConstantRadianceStaysExactAtEverySampleCount) {
    // A closed box of Le = 0.7 and albedo 0 seen from inside: every sample is Le, so every pixel
    // is Le to rounding whatever the number of samples (the box filter's weights sum to one).
    Scene s = furnace(0.f, 0.7f);
    EmbreeScene rt(s);
    LightSet lights(s);
    Camera cam;
    cam.eye = glm::vec3(0.5f, 0.45f, 0.55f);
    cam.target = glm::vec3(0.9f, 0.3f, 0.1f);
    cam.fovDegrees = 100.f;
    PinholeCamera camera(cam, 16, 16);
    for (int n : {1, 2, 3, 5, 7, 16, 31, 32, 33, 64}) {
        RenderOptions o;
        o.mode = RenderMode::Path;
        o.width = o.height = 16;
        o.spp = n;
        const Image img = renderImage(rt, lights, static_cast<const IrradianceSource*>(nullptr), camera, o);
        for (float v : img.rgb) ASSERT_NEAR(v, 0.7f, 1e-6f) << "spp " << n;
    }
}

// A camera far from the scene (inside the 1e11 coordinate limit) sees what a near one sees.
// A plane of albedo a under a sun of irradiance E shows a E / pi in every pixel in gather and
// path modes (the shadow rays and the bounces escape: exact to float rounding, hence 1e-4). Before
// the camera rays were traced from the scene's box and their hit points taken on the triangle,
// a camera 1e5 units away got self-shadowing rings, 1e9 black pixels (issue #28's second sweep).
// Direct mode reads the cache at the same points as from near: the same mean to 0.5%.
TEST(Render, AFarCameraSeesWhatANearOneSees) {
    Scene s;
    s.materials.push_back(Material{"floor", glm::vec3(0.5f), glm::vec3(0.f)});
    addQuad(s, {-1, 0, -1}, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}, 0);  // faces +y
    s.directionalLights.push_back(DirectionalLight{"sun", {0.f, -1.f, 0.f}, glm::vec3(2.f)});
    s.sourcePath = "plane";
    const OctreeCache cache = bakeScene(s, 32, 200000);
    EmbreeScene rt(s);
    LightSet lights(s);
    const float expected = 0.5f * 2.f / float(M_PI);
    double nearDirect = 0.0;
    for (double d : {10.0, 1e5, 1e7, 1e9, 9e10}) {
        Camera cam;
        // Obliquely (an axis-aligned view would make the float arithmetic exact), 28 degrees
        // off the normal: the frame covers a 1 x 1.14 patch of the 2 x 2 plane around the target.
        const glm::dvec3 target(0.1, 0.0, 0.2), view = glm::normalize(glm::dvec3(0.3, 1.0, 0.45));
        cam.eye = glm::vec3(target + d * view);
        cam.target = glm::vec3(target);
        cam.up = glm::vec3(0.f, 0.f, 1.f);
        cam.fovDegrees = float(2.0 * std::atan(0.5 / d) * 180.0 / M_PI);
        const PinholeCamera camera(cam, 16, 16);
        for (RenderMode mode : {RenderMode::Gather, RenderMode::Path, RenderMode::Direct}) {
            RenderOptions o;
            o.mode = mode;
            o.width = o.height = 16;
            o.spp = 4;
            o.gatherRays = 4;
            const Image img = renderImage(rt, lights, &cache, camera, o);
            if (mode == RenderMode::Direct) {
                if (d == 10.0) nearDirect = meanChannel(img, 0);
                EXPECT_NEAR(meanChannel(img, 0), nearDirect, 0.005 * nearDirect) << "distance " << d;
                continue;
            }
            for (size_t i = 0; i < img.rgb.size(); ++i)
                ASSERT_NEAR(img.rgb[i], expected, 1e-4f * expected)
                    << renderModeName(mode) << ", distance " << d << ", value " << i;
        }
    }
}

TEST(Camera, PixelAngle) {
    Camera cam;
    cam.eye = glm::vec3(0.f);
    cam.target = glm::vec3(0.f, 0.f, 1.f);
    cam.fovDegrees = 90.f;
    // tan(45 deg) = 1: the shorter axis (height 100) spans 2 units at distance 1.
    EXPECT_NEAR(PinholeCamera(cam, 200, 100).pixelAngle(), 2.f / 100.f, 1e-6f);
    EXPECT_NEAR(PinholeCamera(cam, 100, 400).pixelAngle(), 2.f / 100.f, 1e-6f);
}

// --half refuses a pixel beyond half precision, as `bake --half` refuses such a grid: OIIO
// would store it as Inf, with success (issue #28's sweep: a bright render, 6 Inf pixels, exit 0).
// 65504 itself is a half float and is written; the next float above it is not, and the message
// shows it as a float (9 digits): 4 digits printed it as 6.55e+04, which reads as below 65504.
TEST(ImageIo, HalfRefusesAPixelBeyondHalfPrecision) {
    test::TempDir dir;
    Image img;
    img.width = 3;
    img.height = 2;
    img.rgb.assign(18, 0.5f);
    img.rgb[3 * 4 + 1] = 65504.f;  // pixel (1, 1), green
    writeImage(img, dir.path("ok.exr"), /*half=*/true);
    EXPECT_EQ(readImage(dir.path("ok.exr")).rgb[3 * 4 + 1], 65504.f);
    img.rgb[3 * 5 + 2] = std::nextafter(65504.f, 1e30f);  // pixel (2, 1), blue
    try {
        writeImage(img, dir.path("h.exr"), /*half=*/true);
        FAIL() << "accepted";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), dir.path("h.exr") + ": half: pixel (2, 1) holds 65504.0039, beyond "
                                         "half precision's 65504; write it without half");
    }
    EXPECT_FALSE(test::fileExists(dir.path("h.exr")));
    // An image whose brightest pixel is below half's normal range would be stored with fewer
    // digits or as black (sweep 19's all-zero --half cache, here as an image).
    img.rgb.assign(18, 1e-6f);
    try {
        writeImage(img, dir.path("dim.exr"), /*half=*/true);
        FAIL() << "accepted";
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), dir.path("dim.exr") + ": half: the brightest pixel holds 9.99999997e-07, "
                                         "below half precision's smallest normal number 6.1e-05 (it would be "
                                         "stored with fewer digits, or as 0); write it without half");
    }
    EXPECT_FALSE(test::fileExists(dir.path("dim.exr")));
    img.rgb.assign(18, 0.f);  // black is exact in half
    writeImage(img, dir.path("black.exr"), /*half=*/true);
    writeImage(img, dir.path("f.exr"));  // a float .exr holds it
}

TEST(ImageIo, ExrAndPngRoundTrip) {
    test::TempDir dir;
    Image img;
    img.width = 7;
    img.height = 5;
    for (int i = 0; i < 7 * 5 * 3; ++i) img.rgb.push_back(float(i) / 104.f * 1.5f);
    writeImage(img, dir.path("a.exr"));
    Image exr = readImage(dir.path("a.exr"));
    EXPECT_EQ(exr.width, 7);
    EXPECT_EQ(exr.height, 5);
    EXPECT_EQ(exr.rgb, img.rgb);  // float EXR is exact
    writeImage(img, dir.path("h.exr"), /*half=*/true);
    Image half = readImage(dir.path("h.exr"));
    for (size_t i = 0; i < img.rgb.size(); ++i) EXPECT_NEAR(half.rgb[i], img.rgb[i], 1e-3f * (1 + img.rgb[i]));
    writeImage(img, dir.path("a.png"));
    Image png = readImage(dir.path("a.png"));
    ASSERT_EQ(png.rgb.size(), img.rgb.size());
    for (size_t i = 0; i < img.rgb.size(); ++i) {
        const float clamped = std::min(img.rgb[i], 1.f);
        EXPECT_NEAR(png.rgb[i], clamped, 0.01f + 0.02f * clamped) << i;  // 8-bit sRGB
    }
    EXPECT_EQ(linearToSrgb8(0.f), 0);
    EXPECT_EQ(linearToSrgb8(1.f), 255);
    EXPECT_EQ(linearToSrgb8(0.5f), 188);  // sRGB(0.5) = 0.7354
}

TEST(RenderOptionsTest, BadValues) {
    auto msg = [](RenderOptions o) {
        try {
            validate(o);
        } catch (const UsageError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    RenderOptions o;
    o.width = 0;
    EXPECT_EQ(msg(o), "width/height: must be in [1, 65536], got 0x512");
    o = RenderOptions();
    o.spp = 0;
    EXPECT_EQ(msg(o), "spp: must be in [1, 1048576]");
    o = RenderOptions();
    o.spp = 8;
    o.shadeSpp = 9;
    EXPECT_EQ(msg(o), "shade_spp: must be in [1, spp] (got 9 with spp 8), or 0 for automatic");
    o.shadeSpp = -1;
    EXPECT_EQ(msg(o), "shade_spp: must be in [1, spp] (got -1 with spp 8), or 0 for automatic");
    o = RenderOptions();
    o.gatherRays = 0;
    EXPECT_EQ(msg(o), "gather_rays: must be in [1, 65536]");
    // Automatic shaded samples: a quarter of spp rounded up, all of them in path mode.
    o = RenderOptions();
    o.spp = 9;
    EXPECT_EQ(shadedSamples(o), 3);
    o.mode = RenderMode::Path;
    EXPECT_EQ(shadedSamples(o), 9);
    o.shadeSpp = 2;
    EXPECT_EQ(shadedSamples(o), 2);
    EXPECT_THROW(parseRenderMode("photon"), UsageError);
    EXPECT_EQ(parseRenderMode("path"), RenderMode::Path);
}

}  // namespace
}  // namespace vdb_bake
