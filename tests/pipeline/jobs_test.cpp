// The pipeline jobs as a library caller sees them: the bake job bakes through the same code as
// the library's photon pass, reports its stages in order through the observer, checks its
// options by message before loading anything, and its stats agree with the result.
#include <gtest/gtest.h>

#include <mutex>
#include <string>
#include <vector>

#include "test_util.h"
#include "vdb_bake/pipeline/bake_job.h"
#include "vdb_bake/pipeline/render_job.h"
#include "vdb_bake/pipeline/scene_job.h"
#include "vdb_bake/pipeline/stats_json.h"
#include "vdb_bake/photons/photon_tracer.h"
#include "vdb_bake/voxelize/voxelize.h"

namespace vdb_bake {
namespace {

// Records what a job reports.
struct Recorder : JobObserver {
    bool wantsDetails() const override { return true; }
    void detail(const std::string& l) override { details.push_back(l); }
    void notice(const std::string& l) override { notices.push_back(l); }
    void stage(const std::string& n, double s) override {
        stages.push_back(n);
        EXPECT_GE(s, 0.0) << n;
    }
    void beginProgress(const std::string& label, uint64_t) override { ++open, labels.push_back(label); }
    void progress(uint64_t) override {
        std::lock_guard<std::mutex> lock(m);
        ++updates;
    }
    void endProgress(bool) override { --open; }
    std::vector<std::string> details, notices, stages, labels;
    int open = 0;
    uint64_t updates = 0;
    std::mutex m;
};

BakeJobOptions smallBake() {
    BakeJobOptions o;
    o.voxelize.grid.resolution = 24;
    o.photons.photons = 30000;
    return o;
}

// The bake job and the library's photon pass give the same clusters bit for bit (the CLI used to
// bake through a copy of the photon pass).
TEST(BakeJob, SameClustersAsTheLibraryPhotonPass) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobResult job = bakeJob(scene, smallBake());
    OctreeCache direct = voxelize(scene, smallBake().voxelize.grid);
    bakePhotons(scene, direct, smallBake().photons);
    ASSERT_TRUE(job.cache);
    ASSERT_EQ(job.cache->clusters().size(), direct.clusters().size());
    EXPECT_TRUE(job.cache->clusters() == direct.clusters());
    EXPECT_EQ(job.cache->info.radius, direct.info.radius);
    EXPECT_EQ(job.stats.voxels, direct.voxelCount());
    EXPECT_EQ(job.stats.photons.emitted, 30000u);
}

TEST(BakeJob, ReportsStagesInOrderAndBalancesProgress) {
    test::TempDir dir;
    BakeJobOptions o = smallBake();
    o.voxelize.output = dir.path("b.vdb");
    o.statsPath = dir.path("b.json");
    Recorder r;
    JobContext c;
    c.observer = &r;
    const BakeJobResult b = bakeJob(test::cornellScenePath(), o, c);
    const std::vector<std::string> want = {"load", "bvh", "voxelize", "trace+splat", "write", "total"};
    EXPECT_EQ(r.stages, want);
    EXPECT_EQ(r.open, 0);
    EXPECT_GT(r.updates, 0u);
    EXPECT_EQ(r.labels.front(), "load");
    ASSERT_EQ(r.notices.size(), 1u);
    EXPECT_EQ(r.notices[0].rfind("baking " + test::cornellScenePath() + ": 32 triangles", 0), 0u) << r.notices[0];
    EXPECT_TRUE(test::fileExists(dir.path("b.json")));
    // The stats agree with the result and with the file written.
    EXPECT_EQ(b.stats.clusters, b.cache->clusterCount());
    EXPECT_NE(statsJson(b.stats).find("\"voxels\": " + std::to_string(b.cache->voxelCount())), std::string::npos);
}

// Options are checked by message before the scene is read (a missing scene is not reached).
TEST(BakeJob, OptionErrorsComeBeforeLoading) {
    const std::string missing = test::cornellScenePath() + ".missing";
    auto message = [&](const BakeJobOptions& o) -> std::string {
        try {
            validate(o);
            bakeJob(missing, o);
        } catch (const UsageError& e) {
            return e.what();
        } catch (const InputError& e) {
            return std::string("input: ") + e.what();
        }
        return "no error";
    };
    BakeJobOptions o = smallBake();
    o.photons.photons = 0;
    // The library names options as its structs and Python do; the CLI spells them as flags.
    EXPECT_EQ(message(o), "photons: must be >= 1");
    o = smallBake();
    o.voxelize.grid = {};
    o.voxelize.grid.resolution = 1;
    EXPECT_EQ(message(o), "resolution: must be in [2, 32768], got 1");
    o.voxelize.grid.voxelSize = 0.1;
    EXPECT_EQ(message(o), "voxel_size excludes resolution (give one of them)");
    o = smallBake();
    o.voxelize.grid = {};
    o.backend = CacheBackend::KdTreeKnn;
    o.voxelize.mipLevels = 0;  // given, even as 0
    EXPECT_EQ(message(o), "cache_backend kdtree-knn: mip_levels applies to the octree backend only");
    o.voxelize.mipLevels.reset();
    o.knn = 0;
    EXPECT_EQ(message(o), "knn: must be in [1, 100000]");
    o = smallBake();
    o.knn = 5;
    EXPECT_EQ(message(o), "knn: applies to the kd-tree backends (cache_backend kdtree-knn or kdtree-1nn), not octree");
    o = smallBake();
    o.dumpLimit = 10;
    EXPECT_EQ(message(o), "dump_limit: only with dump_photons");
    o = smallBake();
    o.dumpPath = "/tmp/x.vdb";
    o.voxelize.output = "/tmp/x.vdb";
    EXPECT_EQ(message(o), "dump_photons: /tmp/x.vdb is also the file given to output");
    EXPECT_EQ(message(smallBake()), "input: " + missing + ": no such file");
    JobContext c;
    c.threads = -2;
    try {
        bakeJob(missing, smallBake(), c);
        FAIL() << "no error";
    } catch (const UsageError& e) {
        EXPECT_STREQ(e.what(), "threads: must be >= 0 (0 = all cores)");
    }
}

// One bake, several cameras: a render from the in-memory bake matches the render job's own
// in-memory bake of the same options (the render job bakes through bakeJob's stages).
TEST(RenderJob, FromABakeInMemoryMatchesTheRenderJobsOwnBake) {
    const Scene scene = loadSceneJob(test::cornellScenePath());
    const BakeJobOptions bake = smallBake();
    const BakeJobResult baked = bakeJob(scene, bake);
    RenderJobOptions r;
    r.render.width = r.render.height = 16;
    r.render.spp = 1;
    r.render.gatherRays = 4;
    RenderJobOptions own = r;  // the in-memory bake's options; a render of a given bake takes none
    own.bake = bake;
    const RenderJobResult a = renderJob(scene, baked, r);
    const RenderJobResult b = renderJob(scene, own);
    EXPECT_EQ(a.image.rgb, b.image.rgb);
    EXPECT_EQ(a.stats.render.gatherRays, b.stats.render.gatherRays);
    r.camera.name = "nosuch";
    try {
        renderJob(scene, baked, r);
        FAIL() << "no error";
    } catch (const UsageError& e) {
        EXPECT_EQ(std::string(e.what()).rfind("camera: no camera named 'nosuch' in ", 0), 0u) << e.what();
    }
}

}  // namespace
}  // namespace vdb_bake
