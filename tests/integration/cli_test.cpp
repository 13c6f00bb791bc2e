// End-to-end tests of the vdb_bake executable: exit codes, one-line messages, no partial output.
#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <filesystem>
#include <cstdio>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>

#include "cli_run.h"
#include "vdb_edit.h"
#include "test_util.h"
#include "vdb_bake/render/image_io.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;

size_t lineCount(const std::string& s) {
    return size_t(std::count(s.begin(), s.end(), '\n'));
}

TEST(Cli, VoxelizeCornellThenInspect) {
    test::TempDir dir;
    CmdResult v = run(
        "voxelize " + test::cornellScenePath() + " -o " + dir.path("c.vdb") + " --resolution 64",
        dir);
    ASSERT_EQ(v.code, 0) << v.err;
    EXPECT_NE(v.out.find("wrote " + dir.path("c.vdb")), std::string::npos);
    CmdResult i = run("inspect " + dir.path("c.vdb"), dir);
    ASSERT_EQ(i.code, 0) << i.err;
    EXPECT_NE(i.out.find("vdb_bake cache:"), std::string::npos);
    EXPECT_NE(i.out.find("clusters per voxel (histogram):"), std::string::npos);
    CmdResult j = run("inspect --json " + dir.path("c.vdb"), dir);
    ASSERT_EQ(j.code, 0) << j.err;
    auto doc = nlohmann::json::parse(j.out);
    EXPECT_TRUE(doc["is_vdb_bake_cache"].get<bool>());
    EXPECT_EQ(doc["metadata"]["resolution"], "64");
    EXPECT_GT(doc["cache"]["voxels"].get<uint64_t>(), 1000u);
}

TEST(Cli, QuietPrintsNothing) {
    test::TempDir dir;
    CmdResult v = run("voxelize " + test::cornellScenePath() + " -o " + dir.path("c.vdb") +
                          " --resolution 16 --quiet",
                      dir);
    EXPECT_EQ(v.code, 0);
    EXPECT_EQ(v.out, "");
    EXPECT_EQ(v.err, "");
}

std::string readAll(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// A valid little bake (tests/fuzz/corpus) and files made from it or by plain OpenVDB code.
std::string seedCache() {
    return test::sourceDir() + "/tests/fuzz/corpus/cache_load/bake4.vdb";
}

void writeVdb(const std::string& path, openvdb::GridPtrVec grids, const openvdb::MetaMap& meta) {
    openvdb::io::File f(path);
    f.write(grids, meta);
    f.close();
}

// Inputs of the bad-input cases (the issue's list), written into every case's directory.
void writeBadInputs(const test::TempDir& dir) {
    openvdb::initialize();
    dir.write("empty.obj", "");
    dir.write("empty.json", "");
    dir.write("cutface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2");
    dir.write("cut.ply",
              "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
              "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 0\n");
    const std::string gltf = readAll(test::sourceDir() + "/tests/fuzz/corpus/mesh_import/tri.gltf");
    dir.write("cut.gltf", gltf.substr(1, 300));  // the corpus' first byte selects the format
    dir.write("cut.json", "{\"meshes\": [{\"file\": \"tri.obj\"");
    dir.write("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n");
    dir.write("huge.obj", "v 0 0 0\nv 1e20 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("oob.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    dir.write("oob.ply",
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    dir.write("points.obj", "v 0 0 0\nv 1 0 0\np 1\nl 1 2\n");
    dir.write("nogeo.json", "{\"meshes\": []}\n");
    dir.write("nanpos.json",
              "{\"meshes\": [{\"file\": \"tri.obj\", \"transform\": {\"scale\": 1e300}}]}\n");
    dir.write("badidx.json",
              "{\"meshes\": [{\"file\": \"tri.obj\"}], \"cameras\": [{\"name\": 3}]}\n");
    const std::string cache = readAll(seedCache());
    dir.write("cut.vdb", cache.substr(0, 5000));
    dir.write("empty.vdb", "");
    openvdb::FloatGrid::Ptr density = openvdb::FloatGrid::create();
    density->setName("density");
    density->tree().setValueOn(openvdb::Coord(1, 2, 3), 0.5f);
    writeVdb(dir.path("plain.vdb"), {density}, openvdb::MetaMap());  // another tool's VDB
    // vdb_bake's metadata and grids, except cluster_count is missing or an int32 grid (the type
    // of cache_format 1, refused in a file that says cache_format 2).
    openvdb::io::File f(seedCache());
    f.open();
    openvdb::GridPtrVecPtr grids = f.getGrids();
    openvdb::MetaMap::Ptr meta = f.getMetadata();
    f.close();
    openvdb::GridPtrVec noCount, intCount;
    for (const auto& g : *grids)
        if (g->getName() != "cluster_count") noCount.push_back(g);
    intCount = noCount;
    openvdb::Int32Grid::Ptr ic = openvdb::Int32Grid::create();
    ic->setName("cluster_count");
    intCount.push_back(ic);
    writeVdb(dir.path("nocount.vdb"), noCount, *meta);
    // The seed is a cache_format 1 file (int32 counts, no 'cache_format' key): say format 2.
    openvdb::MetaMap meta2(*meta);
    meta2.insertMeta("cache_format", openvdb::Int32Metadata(2));
    writeVdb(dir.path("intcount.vdb"), intCount, meta2);
}

// Runs a failing command; checks the exit code, the single stderr line and that no file (nor a
// temporary) was left in the directory.
void expectFailure(const std::string& args, int code, const std::string& message) {
    test::TempDir dir;
    std::string a = args;
    for (size_t pos; (pos = a.find("@")) != std::string::npos;) a.replace(pos, 1, dir.path(""));
    std::string m = message;
    for (size_t pos; (pos = m.find("@")) != std::string::npos;) m.replace(pos, 1, dir.path(""));
    // Inputs the case needs.
    dir.write("garbage.obj", "this is\nnot an obj\nf a b c\n");
    dir.write("nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n");
    dir.write("tri.stl", "solid x\nendsolid x\n");
    dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("text.vdb", "not a vdb\n");
    writeBadInputs(dir);
    CmdResult r = run(a, dir);
    EXPECT_EQ(r.code, code) << args << "\n" << r.err;
    EXPECT_EQ(lineCount(r.err), 1u) << r.err;
    EXPECT_LT(r.err.size(), 400u) << "error line too long: " << r.err.substr(0, 400);
    EXPECT_NE(r.err.find(m), std::string::npos) << "stderr: " << r.err << "\nexpected: " << m;
    EXPECT_FALSE(test::fileExists(dir.path("out.vdb"))) << args;
    EXPECT_FALSE(test::fileExists(dir.path("out.png"))) << args;
    size_t files = 0;
    for (auto& e : std::filesystem::directory_iterator(dir.path("")))
        if (e.path().filename().string()[0] == '.') ++files;
    EXPECT_EQ(files, 0u) << "temporary file left behind";
}

TEST(Cli, BakeCornellWritesCacheAndStats) {
    test::TempDir dir;
    CmdResult b = run("bake " + test::cornellScenePath() + " -o " + dir.path("b.vdb") +
                          " --resolution 48 --photons 1e5 --seed 3 --memory-limit 16G --stats " +
                          dir.path("s.json"),
                      dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.out.find("radius "), std::string::npos) << b.out;
    EXPECT_NE(b.out.find("(automatic)"), std::string::npos) << b.out;
    std::ifstream in(dir.path("s.json"));
    auto st = nlohmann::json::parse(in);
    EXPECT_EQ(st["photons_emitted"].get<uint64_t>(), 100000u);
    EXPECT_GT(st["hits_splatted"].get<uint64_t>(), 100000u);
    EXPECT_GT(st["photons_per_second"].get<double>(), 0.0);
    EXPECT_GT(st["peak_rss_bytes"].get<uint64_t>(), 0u);
    EXPECT_GT(st["memory_estimate_bytes"].get<uint64_t>(), 0u);
    EXPECT_EQ(st["memory_limit_bytes"].get<uint64_t>(), 16ull << 30);
    EXPECT_NE(b.out.find("peak RSS "), std::string::npos) << b.out;
    for (const char* k : {"load", "voxelize", "bvh", "trace_splat", "write", "total"})
        EXPECT_TRUE(st["seconds"].contains(k)) << k;
    CmdResult i = run("inspect --json " + dir.path("b.vdb"), dir);
    ASSERT_EQ(i.code, 0) << i.err;
    auto doc = nlohmann::json::parse(i.out);
    EXPECT_EQ(doc["metadata"]["photons"], "100000");
    EXPECT_EQ(doc["metadata"]["seed"], "3");
    EXPECT_EQ(doc["metadata"]["max_depth"], "100");
    EXPECT_TRUE(doc["metadata"].contains("scene_hash"));
    EXPECT_TRUE(doc["metadata"].contains("kernel"));
}

TEST(Cli, BakeOnceRenderManyCameras) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    ASSERT_EQ(
        run("bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 48 --photons 5e4 --quiet",
            dir)
            .code,
        0);
    CmdResult r =
        run("render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("a.png") +
                " -o " + dir.path("a.exr") +
                " --width 40 --height 30 --spp 1 --gather-rays 8 --stats " + dir.path("r.json"),
            dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(test::fileExists(dir.path("a.png")));
    EXPECT_TRUE(test::fileExists(dir.path("a.exr")));
    std::ifstream in(dir.path("r.json"));
    auto st = nlohmann::json::parse(in);
    EXPECT_EQ(st["rays"]["primary"].get<uint64_t>(), 40u * 30u);
    // 8 gather rays per primary hit; primary rays that leave the open box get none.
    EXPECT_LE(st["rays"]["gather"].get<uint64_t>(), 40u * 30u * 8u);
    EXPECT_GT(st["rays"]["gather"].get<uint64_t>(), 40u * 30u * 8u / 2);
    EXPECT_EQ(st["rays"]["gather"].get<uint64_t>() % 8, 0u);
    EXPECT_GT(st["cache_queries"].get<uint64_t>(), 0u);
    EXPECT_EQ(st["camera"], "main");
    // A second camera from the same bake, in direct mode.
    CmdResult r2 =
        run("render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("b.png") +
                " --mode direct --eye 278,273,-400 --target 278,100,300 --fov 60 --width 32 "
                "--height 32 --quiet",
            dir);
    EXPECT_EQ(r2.code, 0) << r2.err;
    EXPECT_TRUE(test::fileExists(dir.path("b.png")));
}

// OpenImageIO (and the ~260 libraries Debian's build of it needs) is loaded only by a run that
// reads or writes an image (util/image_codec.h): the dynamic linker's own log (LD_DEBUG=files)
// names every library a process opens. The render's log must name it, or the check proves nothing.
TEST(Cli, OpenImageIOIsLoadedOnlyByARunThatWritesAnImage) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    ::setenv("LD_DEBUG", "files", 1);
    const CmdResult version = run("--version", dir);
    const CmdResult bake = run(
        "bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 16 --photons 2000 --quiet",
        dir);
    const CmdResult inspect = run("inspect " + dir.path("b.vdb"), dir);
    const CmdResult render =
        run("render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("a.png") +
                " --width 8 --height 8 --spp 1 --mode direct --quiet",
            dir);
    ::unsetenv("LD_DEBUG");
    ASSERT_EQ(version.code, 0) << version.err;
    ASSERT_EQ(bake.code, 0) << bake.err;
    ASSERT_EQ(inspect.code, 0) << inspect.err;
    ASSERT_EQ(render.code, 0) << render.err;
    for (const CmdResult* r : {&version, &bake, &inspect}) {
        EXPECT_NE(r->err.find("libtbb"), std::string::npos) << "LD_DEBUG gave no log:\n"
                                                            << r->err.substr(0, 500);
        EXPECT_EQ(r->err.find("libOpenImageIO"), std::string::npos);
        EXPECT_EQ(r->err.find("libvdb_bake_image"), std::string::npos);
    }
    EXPECT_NE(render.err.find("libvdb_bake_image.so"), std::string::npos);
    EXPECT_NE(render.err.find("libOpenImageIO.so"), std::string::npos);
    EXPECT_TRUE(test::fileExists(dir.path("a.png")));
}

// inspect holds every grid that carries vdb_bake's checksum to it, the display grids too (no
// load of the cache reads them; Blender shows them): the add-on checks a file with inspect
// before it imports it (issue #28's sweep, session 18: flipped bits in 'emission' imported).
// Without its image module (an installation that lost it; VDB_BAKE_IMAGE_MODULE names where
// to look instead of the usual places) a run that needs an image stops in one line naming what
// it tried, before it renders, and writes nothing; a run that needs none is not affected.
TEST(Cli, AMissingImageModuleIsOneLineAndNothingIsWritten) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    const std::string render = "render " + scene + " -o " + dir.path("a.png") +
                               " --mode path --path-depth 2 --width 8 --height 8 --spp 1 --quiet";
    dir.write("fake.so", "not a shared object");
    ::setenv("VDB_BAKE_IMAGE_MODULE", dir.path("none.so").c_str(), 1);
    const CmdResult missing = run(render, dir);
    const CmdResult bake = run(
        "bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 16 --photons 2000 --quiet",
        dir);
    ::setenv("VDB_BAKE_IMAGE_MODULE", dir.path("fake.so").c_str(), 1);
    const CmdResult fake = run(render, dir);
    // A name without a directory is a file in the working directory, not a library name.
    ::setenv("VDB_BAKE_IMAGE_MODULE", "fake.so", 1);
    const CmdResult bare =
        test::runArgs({"render", scene, "-o", dir.path("a.png"), "--mode", "path", "--path-depth",
                       "2", "--width", "8", "--height", "8", "--spp", "1", "--quiet"},
                      dir.path(""), 60.0);
    // A FIFO is not opened (dlopen would wait for a writer for ever): the run is killed at 60 s.
    ASSERT_EQ(::mkfifo(dir.path("fifo.so").c_str(), 0600), 0);
    ::setenv("VDB_BAKE_IMAGE_MODULE", dir.path("fifo.so").c_str(), 1);
    const CmdResult fifo =
        test::runArgs({"render", scene, "-o", dir.path("a.png"), "--mode", "path", "--path-depth",
                       "2", "--width", "8", "--height", "8", "--spp", "1", "--quiet"},
                      dir.path(""), 60.0);
    ::unsetenv("VDB_BAKE_IMAGE_MODULE");
    EXPECT_FALSE(fifo.timedOut);
    EXPECT_EQ(fifo.code, 1);
    EXPECT_EQ(
        fifo.err,
        "vdb_bake: error: image support is missing: cannot load libvdb_bake_image.so (tried " +
            dir.path("fifo.so") + ", as VDB_BAKE_IMAGE_MODULE says): " + dir.path("fifo.so") +
            " is not a regular file; reinstall vdb_bake\n");
    EXPECT_EQ(missing.code, 1);
    EXPECT_EQ(
        missing.err,
        "vdb_bake: error: image support is missing: cannot load libvdb_bake_image.so (tried " +
            dir.path("none.so") + ", as VDB_BAKE_IMAGE_MODULE says): " + dir.path("none.so") +
            ": no such file; reinstall vdb_bake\n");
    EXPECT_EQ(fake.code, 1);
    EXPECT_EQ(
        fake.err.rfind(
            "vdb_bake: error: image support is missing: cannot load libvdb_bake_image.so (tried " +
                dir.path("fake.so") + ", as VDB_BAKE_IMAGE_MODULE says): ",
            0),
        0u)
        << fake.err;
    EXPECT_EQ(std::count(fake.err.begin(), fake.err.end(), '\n'), 1) << fake.err;
    EXPECT_EQ(bare.code, 1);
    EXPECT_EQ(bare.err.substr(0, bare.err.find("): ")), fake.err.substr(0, fake.err.find("): ")))
        << bare.err;
    EXPECT_FALSE(test::fileExists(dir.path("a.png")));
    EXPECT_EQ(bake.code, 0) << bake.err;  // no image, no module needed
    EXPECT_TRUE(test::fileExists(dir.path("b.vdb")));
}

TEST(Cli, InspectRefusesADisplayGridThatDoesNotMatchItsChecksum) {
    test::TempDir dir;
    ASSERT_EQ(run("bake " + test::cornellScenePath() + " -o " + dir.path("b.vdb") +
                      " --resolution 16 --photons 5000 --quiet",
                  dir)
                  .code,
              0);
    ASSERT_EQ(run("inspect " + dir.path("b.vdb"), dir).code, 0);
    const std::string p = dir.path("flipped.vdb");
    test::withFirstVoxelSet<openvdb::FloatGrid>(dir.path("b.vdb"), p, "density", 1e-3f,
                                                /*keepChecksum=*/true);
    CmdResult r = run("inspect " + p, dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(r.err, "vdb_bake: error: " + p +
                         ": grid 'density' does not match its checksum (the file is corrupt: "
                         "a value or its place in the grid changed after it was written)\n");
    test::withFirstVoxelSet<openvdb::Vec3fGrid>(dir.path("b.vdb"), p, "emission",
                                                openvdb::Vec3f(1e-3f),
                                                /*keepChecksum=*/true);
    r = run("inspect --json " + p, dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find(p + ": grid 'emission' does not match its checksum"), std::string::npos)
        << r.err;
    // No checksum covers a grid's transform: a display grid placed elsewhere than the cache's
    // grids is refused by name (a flipped exponent bit doubled the density grid's voxel size).
    {
        openvdb::io::File in(dir.path("b.vdb"));
        in.open(false);
        auto meta = in.getMetadata();
        auto grids = in.getGrids();
        in.close();
        for (auto& g : *grids)
            if (g->getName() == "density")
                g->setTransform(
                    openvdb::math::Transform::createLinearTransform(2.0 * g->voxelSize()[0]));
        openvdb::io::File out(dir.path("moved.vdb"));
        out.write(*grids, *meta);
        out.close();
    }
    r = run("inspect " + dir.path("moved.vdb"), dir);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(r.err, "vdb_bake: error: " + dir.path("moved.vdb") +
                         ": grid 'density' has a different transform from 'cluster_count'\n");
    // Without the checksum (a tool that rewrote the grid) the same value is a valid one.
    test::withFirstVoxelSet<openvdb::Vec3fGrid>(dir.path("b.vdb"), p, "emission",
                                                openvdb::Vec3f(1e-3f));
    EXPECT_EQ(run("inspect " + p, dir).code, 0);
}

TEST(Cli, RenderRefusesACacheOfAnotherScene) {
    test::TempDir dir;
    dir.write("m.mtl", "newmtl l\nKd 0.5 0.5 0.5\nKe 1 1 1\n");
    dir.write("lit.obj", "mtllib m.mtl\nusemtl l\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    ASSERT_EQ(run("bake " + dir.path("lit.obj") + " -o " + dir.path("b.vdb") +
                      " --resolution 8 --photons 1000 --quiet",
                  dir)
                  .code,
              0);
    CmdResult r = run("render " + test::cornellScenePath() + " --cache " + dir.path("b.vdb") +
                          " -o " + dir.path("x.png"),
                      dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find(dir.path("b.vdb") + ": cache was baked from a different scene"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("x.png")));
}

TEST(Cli, RenderWithKdTreeBackends) {
    test::TempDir dir;
    for (const char* b : {"kdtree-knn", "kdtree-1nn"}) {
        CmdResult r = run(
            "render " + test::cornellScenePath() + " --cache-backend " + b + " -o " +
                dir.path("k.png") +
                " --photons 2e4 --width 24 --height 24 --spp 1 --gather-rays 4 --knn 20 --stats " +
                dir.path("k.json"),
            dir);
        ASSERT_EQ(r.code, 0) << b << ": " << r.err;
        EXPECT_NE(r.out.find(std::string("into a ") + b + " photon map"), std::string::npos)
            << r.out;
        std::ifstream in(dir.path("k.json"));
        auto st = nlohmann::json::parse(in);
        EXPECT_EQ(st["cache_backend"], b);
        EXPECT_GT(st["cache_queries"].get<uint64_t>(), 0u);
    }
}

TEST(CliErrors, RenderUnknownBackend) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --cache-backend bvh", 2,
                  "--cache-backend: unknown backend 'bvh' (use octree, kdtree-knn or kdtree-1nn)");
}
// bake --cache-backend writes the photon map as points; render --cache reads the backend from
// the file and gives the same image as the in-memory photon map of the same photons.
TEST(Cli, BakeKdTreeBackendsThenRenderFromTheFile) {
    test::TempDir dir;
    const std::string common = " --photons 2e4 --knn 20 --seed 3 --quiet";
    const std::string view = " --width 24 --height 24 --spp 1 --gather-rays 4";
    for (const std::string b : {"kdtree-knn", "kdtree-1nn"}) {
        CmdResult r = run("bake " + test::cornellScenePath() + " -o " + dir.path(b + ".vdb") +
                              " --cache-backend " + b + common + " --stats " + dir.path("s.json"),
                          dir);
        ASSERT_EQ(r.code, 0) << b << ": " << r.err;
        std::ifstream in(dir.path("s.json"));
        auto st = nlohmann::json::parse(in);
        EXPECT_EQ(st["cache_backend"], b);
        EXPECT_GT(st["photons_stored"].get<uint64_t>(), 20000u);  // ~1.9 hits per photon
        EXPECT_GT(st["peak_rss_bytes"].get<uint64_t>(), 0u);
        r = run("render " + test::cornellScenePath() + " --cache " + dir.path(b + ".vdb") + " -o " +
                    dir.path("file.exr") + view + " --knn 20 --seed 3 --quiet --stats " +
                    dir.path("r.json"),
                dir);
        ASSERT_EQ(r.code, 0) << b << ": " << r.err;
        std::ifstream rin(dir.path("r.json"));
        EXPECT_EQ(nlohmann::json::parse(rin)["cache_backend"], b);
        r = run("render " + test::cornellScenePath() + " --cache-backend " + b + " -o " +
                    dir.path("mem.exr") + view + common,
                dir);
        ASSERT_EQ(r.code, 0) << b << ": " << r.err;
        const Image a = readImage(dir.path("file.exr")), m = readImage(dir.path("mem.exr"));
        ASSERT_EQ(a.rgb.size(), m.rgb.size());
        // Positions are stored as float offsets in point voxels: equal up to float rounding,
        // which can only flip exact distance ties between neighbours.
        double sumA = 0, sumM = 0, diff = 0;
        for (size_t i = 0; i < a.rgb.size(); ++i) {
            sumA += a.rgb[i];
            sumM += m.rgb[i];
            diff += std::abs(a.rgb[i] - m.rgb[i]);
        }
        EXPECT_GT(sumA, 0.0) << b;
        EXPECT_LT(diff / sumM, 1e-3) << b;
    }
    // vdb_print sees the point grid and its attributes.
    CmdResult r = run("inspect " + dir.path("kdtree-knn.vdb"), dir);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("photons"), std::string::npos) << r.out;
}

TEST(CliErrors, RenderBackendDisagreesWithCacheFile) {
    test::TempDir dir;
    ASSERT_EQ(run("bake " + test::cornellScenePath() + " -o " + dir.path("k.vdb") +
                      " --cache-backend kdtree-knn --photons 2000 --quiet",
                  dir)
                  .code,
              0);
    CmdResult r = run("render " + test::cornellScenePath() + " --cache " + dir.path("k.vdb") +
                          " --cache-backend octree -o " + dir.path("x.png"),
                      dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("--cache-backend octree: " + dir.path("k.vdb") + " is a kdtree-knn bake"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(lineCount(r.err), 1u) << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("x.png")));
}

TEST(CliErrors, BakeKdTreeBackendWithResolution) {
    expectFailure(
        "bake " + test::cornellScenePath() +
            " -o @out.vdb --cache-backend kdtree-1nn --resolution 64",
        2,
        "--cache-backend kdtree-1nn: --voxel-size/--resolution apply to the octree backend only");
}
TEST(CliErrors, BakeBadKnn) {
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --cache-backend kdtree-knn --knn 0", 2,
        "--knn: must be in [1, 100000]");
}
TEST(CliErrors, BakeUnknownBackend) {
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --cache-backend grid", 2,
                  "--cache-backend: unknown backend 'grid' (use octree, kdtree-knn or kdtree-1nn)");
}

TEST(CliErrors, RenderBadKnn) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --cache-backend kdtree-knn --knn 0", 2,
        "--knn: must be in [1, 100000]");
}
TEST(CliErrors, RenderBadFov) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --fov 200", 2,
                  "--fov: must be in (0, 180) degrees");
}
TEST(CliErrors, RenderBadSpp) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --spp 0", 2,
                  "--spp: must be in [1, 1048576]");
}
TEST(CliErrors, RenderBadLightSamples) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --light-samples 0", 2,
                  "--light-samples: must be in [1, 1024]");
}
TEST(CliErrors, RenderBadPathDepth) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mode path --path-depth 0",
                  2, "--path-depth: must be >= 1");
}
TEST(CliErrors, RenderBadGatherRays) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --gather-rays 0", 2,
                  "--gather-rays: must be in [1, 65536]");
}
// Options that the mode, the output or the backend do not use are refused, not ignored
// (pipeline validate: the Python module meets the same rule, tests/python/test_rules.py).
TEST(CliErrors, RenderGatherOptionsOutsideGatherMode) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --mode direct --gather-rays 8", 2,
        "--gather-rays: applies to gather mode only, not direct");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --mode direct --light-samples 2", 2,
        "--light-samples: applies to gather mode only, not direct");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --mode path --light-samples 2", 2,
        "--light-samples: applies to gather mode only, not path (a path samples one light per "
        "vertex)");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mode path --gather-rays 2",
                  2, "--gather-rays: applies to gather mode only, not path");
}
TEST(CliErrors, RenderPathDepthOutsidePathMode) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --path-depth 3", 2,
                  "--path-depth: applies to path mode only, not gather");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --mode direct --path-depth 3", 2,
        "--path-depth: applies to path mode only, not direct");
}
TEST(CliErrors, RenderHalfWithoutAnExrOutput) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --half", 2,
                  "--half: applies to .exr outputs only, and none is given");
}
TEST(CliErrors, RenderCacheBackendInPathMode) {
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --mode path --cache-backend kdtree-knn",
                  2, "--cache-backend kdtree-knn: path mode uses no cache");
}
TEST(CliErrors, BakeAccumulatorWithAKdTreeBackend) {
    for (const char* mode : {"shared", "per-thread"})
        expectFailure("bake " + test::cornellScenePath() +
                          " -o @out.vdb --cache-backend kdtree-knn --accumulator " + mode,
                      2,
                      std::string("--accumulator ") + mode +
                          ": applies to the octree backend only (a kdtree-knn bake stores photons, "
                          "not sums)");
}

TEST(CliErrors, RenderUpParallelToView) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --eye 0,0,0 --target 0,0,1 --up 0,0,2",
        2, "camera: up is zero or parallel to the view direction");
}
TEST(CliErrors, RenderUpWithoutEyeAndTarget) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --up 0,0,1", 2,
                  "--up: applies with --eye and --target (a camera given by them), not to the "
                  "scene's camera");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --camera main --up 0,0,1", 2,
        "--up: applies with --eye and --target (a camera given by them), not to --camera main");
}
TEST(CliErrors, RenderCameraAndEyeTogether) {
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --camera main --eye 0,0,0 --target 0,0,1",
                  2, "--camera cannot be combined with --eye/--target");
}

TEST(CliErrors, RenderUnknownMode) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mode photon", 2,
                  "--mode: unknown mode 'photon' (use direct, gather or path)");
}
TEST(CliErrors, RenderZeroSize) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --width 0", 2,
                  "--width/--height: must be in [1, 65536], got 0x512");
}
TEST(CliErrors, RenderUnwritableOutput) {
    expectFailure("render " + test::cornellScenePath() + " -o @nodir/out.png", 1,
                  "@nodir/out.png: directory '@nodir' does not exist");
}
TEST(CliErrors, RenderUnknownImageFormat) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.xyz", 2,
        "@out.xyz: output images are .png (8-bit sRGB) or .exr (linear float), not '.xyz'");
    // Formats OIIO writes were given the PNG's 8-bit sRGB pixels: an .hdr of clamped sRGB
    // values, silently not the radiance it is read as (issue #28's sweep).
    for (const char* ext : {"hdr", "HDR", "tif", "jpg"})
        expectFailure("render " + test::cornellScenePath() + " -o @out.png -o @out." + ext, 2,
                      std::string("@out.") + ext +
                          ": output images are .png (8-bit sRGB) or .exr (linear float), not '." +
                          ext + "'");
}
TEST(CliErrors, RenderUnknownCamera) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --camera top --mode path", 2,
        "--camera: no camera named 'top' in " + test::cornellScenePath() + " (it has: main)");
}
TEST(CliErrors, RenderMissingCache) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --cache @none.vdb", 1,
                  "@none.vdb: no such file");
}
TEST(CliErrors, RenderEyeWithoutTarget) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --eye 0,0,0", 2,
                  "--eye and --target must be given together");
}

TEST(CliErrors, BakeSceneWithoutLights) {
    expectFailure("bake @tri.obj -o @out.vdb", 1,
                  "@tri.obj: scene has no lights (no emissive material and no point, spot, area, "
                  "directional or environment light with power > 0)");
}
TEST(CliErrors, BakeZeroPhotons) {
    expectFailure("bake @tri.obj -o @out.vdb --photons 0", 2,
                  "--photons: must be a whole number >= 1");
}
TEST(CliErrors, BakeFractionalPhotons) {
    expectFailure("bake @tri.obj -o @out.vdb --photons 2.5", 2,
                  "--photons: must be a whole number >= 1");
}
TEST(CliErrors, BakeNegativeRadius) {
    expectFailure("bake @tri.obj -o @out.vdb --radius -1", 2, "--radius: must be > 0");
}
TEST(CliErrors, BakeBadMaxDepth) {
    expectFailure("bake @tri.obj -o @out.vdb --max-depth 0", 2, "--max-depth: must be >= 1");
}
TEST(CliErrors, BakeUnknownFlag) {
    expectFailure("bake @tri.obj -o @out.vdb --photon 10", 2, "vdb_bake: error: ");
}
TEST(CliErrors, BakeStatsDirectoryMissing) {
    expectFailure("bake @tri.obj -o @out.vdb --stats @nodir/s.json", 1,
                  "@nodir/s.json: directory '@nodir' does not exist");
}
// An output that is a directory names its flag (sweep 19: `--stats .` said ".: is a directory",
// exit 1), as a bad flag value: exit 2.
TEST(CliErrors, AnOutputThatIsADirectoryNamesItsFlag) {
    expectFailure("bake @tri.obj -o @out.vdb --stats @", 2,
                  "vdb_bake: error: --stats: @ is a directory, not a file name");
    expectFailure("render " + test::cornellScenePath() + " --mode path -o @out.png --stats @", 2,
                  "vdb_bake: error: --stats: @ is a directory, not a file name");
}

TEST(CliErrors, BakeOverMemoryLimit) {
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --resolution 2048 --memory-limit 1.5G",
        1, "vdb_bake: error: --memory-limit: estimated peak memory ");
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --resolution 2048 --memory-limit 1.5G",
        1, "M voxels, ~");
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --resolution 2048 --memory-limit 1.5G",
        1, " exceeds the limit of 1.50 GiB; nothing was done");
}
TEST(CliErrors, VoxelizeOverMemoryLimit) {
    expectFailure("voxelize @tri.obj -o @out.vdb --memory-limit 1M", 1,
                  "exceeds the limit of 1.00 MiB");
}
TEST(CliErrors, RenderImageOverMemoryLimit) {
    // (An image larger than the machine is refused without a limit:
    // Limits.AnImageLargerThanTheMachine*.)
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --mode path --width 8192 --height 8192 --memory-limit 1G",
                  1, "(image 1.69 GiB) exceeds the limit of 1.00 GiB");
}
TEST(CliErrors, RenderCacheOverMemoryLimit) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --resolution 4096 --memory-limit 2G",
        1, "(image 6.75 MiB, in-memory bake ~");
}
TEST(CliErrors, BadMemoryLimit) {
    expectFailure("bake @tri.obj -o @out.vdb --memory-limit 4X", 2,
                  "vdb_bake: error: --memory-limit: unknown unit 'X', got '4X' (expected a size "
                  "like 512M, 4G or 1.5G)");
    expectFailure("render @tri.obj -o @out.png --memory-limit -1G", 2,
                  "--memory-limit: must be > 0, got '-1G'");
    expectFailure("voxelize @tri.obj -o @out.vdb --memory-limit 0", 2,
                  "--memory-limit: must be at least 1 byte, got '0'");
}

// The issue's bad-input list, every subcommand that reads the input.
TEST(CliErrors, EmptyMeshFile) {
    expectFailure("voxelize @empty.obj -o @out.vdb", 1,
                  "vdb_bake: error: @empty.obj: file is empty");
}
TEST(CliErrors, EmptySceneFile) {
    expectFailure("bake @empty.json -o @out.vdb", 1, "vdb_bake: error: @empty.json: file is empty");
}
TEST(CliErrors, TruncatedObj) {
    expectFailure("voxelize @cutface.obj -o @out.vdb", 1, "@cutface.obj: cannot import: ");
}
TEST(CliErrors, TruncatedPly) {
    expectFailure("bake @cut.ply -o @out.vdb", 1,
                  "@cut.ply: malformed PLY data: the header announces ");
}
TEST(CliErrors, TruncatedGltf) {
    expectFailure("render @cut.gltf -o @out.png --eye 0,0,-3 --target 0,0,0", 1,
                  "@cut.gltf: invalid glTF JSON: parse error at line ");
}
TEST(CliErrors, TruncatedJson) {
    expectFailure("voxelize @cut.json -o @out.vdb", 1,
                  "@cut.json: invalid JSON: parse error at line 1, column 31: syntax error while "
                  "parsing object");
}
TEST(CliErrors, InfiniteVertex) {
    expectFailure("bake @inf.obj -o @out.vdb", 1, "@inf.obj: vertex 3 has a non-finite coordinate");
}
TEST(CliErrors, HugeVertex) {
    expectFailure("voxelize @huge.obj -o @out.vdb", 1,
                  "@huge.obj: vertex 2 has a coordinate beyond 1e11");
}
TEST(CliErrors, TransformMakesHugeVertex) {
    expectFailure("voxelize @nanpos.json -o @out.vdb", 1,
                  "@tri.obj: vertex 2 has a coordinate beyond 1e11");
}
TEST(CliErrors, ObjIndexOutOfRange) {
    expectFailure("voxelize @oob.obj -o @out.vdb", 1,
                  "@oob.obj: cannot import: OBJ: vertex index out of range");
}
TEST(CliErrors, PlyIndexOutOfRange) {
    expectFailure("voxelize @oob.ply -o @out.vdb", 1, "@oob.ply: face 1 references vertex 8 of 3");
}
TEST(CliErrors, OnlyPointsAndLines) {
    expectFailure("voxelize @points.obj -o @out.vdb", 1,
                  "@points.obj: cannot import: No meshes remaining");
}
TEST(CliErrors, SceneWithoutGeometry) {
    expectFailure("bake @nogeo.json -o @out.vdb", 1, "@nogeo.json: scene has no triangles");
    expectFailure("render @nogeo.json -o @out.png --mode path", 1,
                  "@nogeo.json: scene has no triangles");
}
TEST(CliErrors, JsonWrongType) {
    expectFailure("voxelize @badidx.json -o @out.vdb", 1,
                  "@badidx.json: cameras[0]: missing string 'name'");
}
TEST(CliErrors, SceneIsADirectory) {
    expectFailure("voxelize @ -o @out.vdb", 1, "is a directory, not a scene file");
}
TEST(CliErrors, TruncatedCache) {
    // OpenVDB's message quotes a string read with a garbage length; it must stay one short line.
    expectFailure("render " + test::cornellScenePath() + " --cache @cut.vdb -o @out.png", 1,
                  "@cut.vdb: not a readable VDB file (");
    expectFailure("inspect @cut.vdb", 1, "@cut.vdb: not a readable VDB file (");
}
TEST(CliErrors, EmptyCache) {
    expectFailure("render " + test::cornellScenePath() + " --cache @empty.vdb -o @out.png", 1,
                  "@empty.vdb: not a readable VDB file");
}
TEST(CliErrors, CacheFromAnotherTool) {
    expectFailure("render " + test::cornellScenePath() + " --cache @plain.vdb -o @out.png", 1,
                  "@plain.vdb: not a vdb_bake cache (no 'vdb_bake_version' metadata)");
}
TEST(CliErrors, CacheMissingGrid) {
    expectFailure("render " + test::cornellScenePath() + " --cache @nocount.vdb -o @out.png", 1,
                  "@nocount.vdb: grid 'cluster_count' is missing");
}
TEST(CliErrors, CacheMistypedGrid) {
    expectFailure(
        "render " + test::cornellScenePath() + " --cache @intcount.vdb -o @out.png", 1,
        "@intcount.vdb: grid 'cluster_count' has type int32, expected float (cache_format 2)");
}
TEST(CliErrors, DuplicateFlag) {
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 8 --resolution 16", 2,
                  "vdb_bake: error: --resolution: At Most 1 required but received 2");
    expectFailure("bake @tri.obj -o @out.vdb -o @out2.vdb", 2,
                  "--output: At Most 1 required but received 2");
}
TEST(CliErrors, TooManyPhotons) {
    expectFailure("bake @tri.obj -o @out.vdb --photons 1e13", 2,
                  "--photons: at most 2^40 photons per bake");
}

TEST(Cli, DegenerateTrianglesAreSkippedWithAWarningCount) {
    test::TempDir dir;
    dir.write("m.mtl", "newmtl l\nKd 0.5 0.5 0.5\nKe 1 1 1\n");
    dir.write(
        "d.obj",
        "mtllib m.mtl\nusemtl l\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 3 3 1\n");
    CmdResult v =
        run("voxelize " + dir.path("d.obj") + " -o " + dir.path("v.vdb") + " --resolution 8", dir);
    EXPECT_EQ(v.code, 0) << v.err;
    EXPECT_EQ(v.err, "vdb_bake: warning: " + dir.path("d.obj") +
                         ": 2 degenerate (zero-area) triangles skipped\n");
    CmdResult b = run(
        "bake " + dir.path("d.obj") + " -o " + dir.path("b.vdb") + " --resolution 8 --photons 100",
        dir);
    EXPECT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.err.find("vdb_bake: warning: " + dir.path("d.obj") + ": 2 degenerate"),
              std::string::npos)
        << b.err;
    EXPECT_TRUE(test::fileExists(dir.path("b.vdb")));
}

TEST(CliErrors, MissingScene) {
    expectFailure("voxelize @missing.obj -o @out.vdb", 1,
                  "vdb_bake: error: @missing.obj: no such file");
}
TEST(CliErrors, UnsupportedFormat) {
    expectFailure("voxelize @tri.stl -o @out.vdb", 1, "@tri.stl: unsupported format '.stl'");
}
TEST(CliErrors, MalformedObj) {
    expectFailure("voxelize @garbage.obj -o @out.vdb", 1, "@garbage.obj: cannot import: ");
}
TEST(CliErrors, NanVertex) {
    expectFailure("voxelize @nan.obj -o @out.vdb", 1,
                  "@nan.obj: vertex 2 has a non-finite coordinate");
}
TEST(CliErrors, ZeroTriangles) {
    expectFailure("voxelize @degenerate.obj -o @out.vdb", 1,
                  "@degenerate.obj: scene has no triangles");
}
TEST(CliErrors, OutputDirectoryMissing) {
    expectFailure("voxelize @tri.obj -o @nodir/out.vdb", 1,
                  "@nodir/out.vdb: directory '@nodir' does not exist");
}
TEST(CliErrors, UnknownFlag) {
    expectFailure("voxelize @tri.obj -o @out.vdb --resolutoin 8", 2, "vdb_bake: error: ");
}
TEST(CliErrors, ConflictingFlags) {
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 8 --voxel-size 0.1", 2,
                  "--voxel-size excludes --resolution");
}
TEST(CliErrors, ResolutionOutOfRange) {
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 1", 2,
                  "--resolution: must be in [2, 32768], got 1");
}
TEST(CliErrors, NegativeVoxelSize) {
    expectFailure("voxelize @tri.obj -o @out.vdb --voxel-size -2", 2,
                  "--voxel-size: must be a positive finite number");
}
TEST(CliErrors, BadThreads) {
    expectFailure("voxelize @tri.obj -o @out.vdb --threads -1", 2, "--threads: must be >= 0");
}
TEST(CliErrors, NoSubcommand) {
    expectFailure("", 2, "vdb_bake: error: ");
}
TEST(CliErrors, InspectNotVdb) {
    expectFailure("inspect @text.vdb", 1, "@text.vdb: not a readable VDB file");
}

// MIP levels (issue #7 part B): bake writes them, render --filter mip reads them.
TEST(Cli, BakeWithMipLevelsThenRenderFiltered) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    CmdResult b =
        run("bake " + scene + " -o " + dir.path("b.vdb") +
                " --resolution 32 --photons 2e4 --mip-levels 3 --stats " + dir.path("s.json"),
            dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.out.find("3 MIP levels (voxel "), std::string::npos) << b.out;
    std::ifstream sin(dir.path("s.json"));
    auto st = nlohmann::json::parse(sin);
    EXPECT_EQ(st["mip_levels"], 3);
    EXPECT_TRUE(st["seconds"].contains("mip"));
    CmdResult i = run("inspect --json " + dir.path("b.vdb"), dir);
    ASSERT_EQ(i.code, 0) << i.err;
    auto doc = nlohmann::json::parse(i.out);
    EXPECT_EQ(doc["metadata"]["mip_levels"], "3");
    std::set<std::string> names;
    for (const auto& g : doc["grids"]) names.insert(g["name"].get<std::string>());
    for (const char* g : {"cluster_count_mip1", "irradiance_mip1", "irradiance_back_mip2",
                          "normal_mip3", "area_mip3"})
        EXPECT_TRUE(names.count(g)) << g;
    for (const std::string f : {"mip", "trilinear"}) {
        CmdResult r =
            run("render " + scene + " --cache " + dir.path("b.vdb") + " -o " +
                    dir.path(f + ".exr") + " --filter " + f +
                    " --width 24 --height 24 --spp 1 --gather-rays 8 --stats " + dir.path("r.json"),
                dir);
        ASSERT_EQ(r.code, 0) << f << ": " << r.err;
        EXPECT_NE(r.out.find(", " + f + " filter"), std::string::npos) << r.out;
        std::ifstream rin(dir.path("r.json"));
        auto rs = nlohmann::json::parse(rin);
        EXPECT_EQ(rs["filter"], f);
        EXPECT_EQ(rs["mip_levels"], 3);
        EXPECT_GT(rs["cache_queries"].get<uint64_t>(), 0u);
        if (f == "mip") {  // gather footprints at resolution 32 reach the coarse levels
            EXPECT_GT(rs["mip_level_mean"].get<double>(), 0.5);
            EXPECT_LE(rs["mip_level_mean"].get<double>(), 3.0);
            EXPECT_NE(r.out.find("MIP lookups: "), std::string::npos) << r.out;
        } else {
            EXPECT_EQ(rs["mip_level_mean"].get<double>(), 0.0);
        }
    }
    EXPECT_NE(readAll(dir.path("mip.exr")), readAll(dir.path("trilinear.exr")));
    // A bias and the direct view; an in-memory bake builds its own levels.
    EXPECT_EQ(run("render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("d.png") +
                      " --mode direct --filter mip --mip-bias -0.5 --width 16 --height 16 --quiet",
                  dir)
                  .code,
              0);
    CmdResult m = run("render " + scene + " -o " + dir.path("m.png") +
                          " --filter mip --resolution 16 --photons 5000"
                          " --width 16 --height 16 --spp 1 --gather-rays 4",
                      dir);
    ASSERT_EQ(m.code, 0) << m.err;
    EXPECT_NE(m.out.find("3 MIP levels"), std::string::npos) << m.out;  // resolution 16: at most 3
    EXPECT_NE(m.out.find("mip filter (3 levels, bias 0)"), std::string::npos) << m.out;
    // voxelize writes levels too (unlit).
    ASSERT_EQ(run("voxelize " + scene + " -o " + dir.path("v.vdb") +
                      " --resolution 16 --mip-levels 2 --quiet",
                  dir)
                  .code,
              0);
    CmdResult vi = run("inspect " + dir.path("v.vdb"), dir);
    EXPECT_NE(vi.out.find("cluster_count_mip2"), std::string::npos) << vi.out;
    EXPECT_EQ(vi.out.find("cluster_count_mip3"), std::string::npos) << vi.out;
}

TEST(CliErrors, MipLevelsNegative) {
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --mip-levels -1", 2,
                  "vdb_bake: error: --mip-levels: must be >= 0, got -1");
    expectFailure("voxelize @tri.obj -o @out.vdb --mip-levels -3", 2,
                  "--mip-levels: must be >= 0, got -3");
}
TEST(CliErrors, MipLevelsTooManyForTheGrid) {
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --resolution 16 --mip-levels 4", 2,
        "vdb_bake: error: --mip-levels: at most 3 for a grid of resolution 16 (a level-L voxel is "
        "2^L "
        "voxels wide and the coarsest level must keep 2 across the scene), got 4");
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --mip-levels 40", 2,
                  "--mip-levels: at most 7 for a grid of resolution 256 (");  // the default grid
    expectFailure("voxelize @tri.obj -o @out.vdb --voxel-size 0.25 --mip-levels 3", 2,
                  "--mip-levels: at most 2 for a grid of resolution 5");
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --filter mip --resolution 16 --mip-levels 4",
                  2, "--mip-levels: at most 3 for a grid of resolution 16");
}
TEST(CliErrors, MipLevelsWithAKdTreeBackend) {
    expectFailure("bake " + test::cornellScenePath() +
                      " -o @out.vdb --cache-backend kdtree-knn --mip-levels 2",
                  2, "--cache-backend kdtree-knn: --mip-levels applies to the octree backend only");
}
TEST(CliErrors, RenderMipFilterOnACacheWithoutLevels) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --filter mip --cache " + seedCache(),
        2,
        "vdb_bake: error: --filter mip: " + seedCache() +
            " has no MIP levels (bake it with --mip-levels K)");
}
TEST(CliErrors, RenderUnknownFilter) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --filter box", 2,
                  "--filter: unknown filter 'box' (use nearest, trilinear or mip)");
}
TEST(CliErrors, RenderFilterInPathMode) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --mode path --filter trilinear", 2,
        "--filter trilinear: path mode does not read the cache");
}
TEST(CliErrors, RenderFilterWithAKdTreeBackend) {
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --cache-backend kdtree-1nn --filter mip",
                  2, "--filter mip: applies to the octree backend only, not kdtree-1nn");
}
TEST(CliErrors, RenderMipBiasWithoutMip) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mip-bias 1", 2,
                  "--mip-bias: applies to --filter mip only");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --filter mip --mip-bias 17",
                  2, "--mip-bias: must be in [-16, 16] levels");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --filter mip --mip-bias nan",
                  2, "--mip-bias");
}
TEST(CliErrors, RenderMipLevelsMisused) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mip-levels 2", 2,
                  "--mip-levels: only used with --filter mip");
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --filter mip --mip-levels 2 --cache " + seedCache(),
                  2,
                  "--mip-levels: applies to the in-memory bake; " + seedCache() +
                      " brings its own MIP levels");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --filter mip --mip-levels -1", 2,
        "--mip-levels: must be >= 0, got -1");
}
// A cache whose MIP level lost a grid: one line naming file and grid, exit 1, no image.
TEST(CliErrors, RenderCacheWithABrokenMipLevel) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    ASSERT_EQ(run("bake " + scene + " -o " + dir.path("b.vdb") +
                      " --resolution 16 --photons 2000 --mip-levels 2 --quiet",
                  dir)
                  .code,
              0);
    openvdb::initialize();
    openvdb::io::File f(dir.path("b.vdb"));
    f.open();
    openvdb::GridPtrVecPtr grids = f.getGrids();
    openvdb::MetaMap::Ptr meta = f.getMetadata();
    f.close();
    openvdb::GridPtrVec kept;
    for (const auto& g : *grids)
        if (g->getName() != "normal_mip2") kept.push_back(g);
    writeVdb(dir.path("broken.vdb"), kept, *meta);
    CmdResult r = run("render " + scene + " --cache " + dir.path("broken.vdb") + " -o " +
                          dir.path("x.png") + " --filter mip --width 8 --height 8",
                      dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err,
              "vdb_bake: error: " + dir.path("broken.vdb") + ": grid 'normal_mip2' is missing\n");
    EXPECT_FALSE(test::fileExists(dir.path("x.png")));
}

}  // namespace
}  // namespace vdb_bake

namespace vdb_bake {
namespace {

openvdb::GridPtrVecPtr readVdb(const std::string& path, openvdb::MetaMap::Ptr* meta) {
    openvdb::initialize();
    openvdb::io::File f(path);
    f.open();
    auto grids = f.getGrids();
    *meta = f.getMetadata();
    f.close();
    return grids;
}

openvdb::GridBase::Ptr gridNamed(const openvdb::GridPtrVec& grids, const std::string& name) {
    for (const auto& g : grids)
        if (g->getName() == name) return g;
    return nullptr;
}

// Issue #7: display grids for Blender/Houdini, file metadata, and the photon dump.
TEST(Cli, BakeWritesDisplayGridsMetadataAndAPhotonDump) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    CmdResult b = run("bake " + scene + " -o " + dir.path("b.vdb") +
                          " --resolution 32 --photons 2e4 --seed 4" + " --dump-photons " +
                          dir.path("p.vdb") + " --dump-limit 10000 --stats " + dir.path("s.json"),
                      dir);
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_NE(b.out.find("wrote " + dir.path("p.vdb") + ": "), std::string::npos) << b.out;
    openvdb::MetaMap::Ptr meta;
    auto grids = readVdb(dir.path("b.vdb"), &meta);
    ASSERT_GE(grids->size(), 3u);
    auto density = openvdb::gridPtrCast<openvdb::FloatGrid>(gridNamed(*grids, "density"));
    auto color = openvdb::gridPtrCast<openvdb::Vec3fGrid>(gridNamed(*grids, "emission"));
    ASSERT_TRUE(density && color && gridNamed(*grids, "color"));
    EXPECT_EQ(density->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(color->getVectorType(), openvdb::VEC_INVARIANT);
    EXPECT_EQ(gridNamed(*grids, "Cd"), nullptr);
    EXPECT_EQ(color->activeVoxelCount(), gridNamed(*grids, "cluster_count")->activeVoxelCount());
    EXPECT_EQ(
        meta->metaValue<std::string>("command_line").rfind("vdb_bake bake " + scene + " -o ", 0),
        0u)
        << meta->metaValue<std::string>("command_line");
    EXPECT_EQ(meta->metaValue<int64_t>("photons"), 20000);
    EXPECT_EQ(meta->metaValue<int64_t>("seed"), 4);

    openvdb::MetaMap::Ptr dm;
    auto points = readVdb(dir.path("p.vdb"), &dm);
    ASSERT_EQ(points->size(), 1u);
    auto pg = openvdb::gridPtrCast<openvdb::points::PointDataGrid>((*points)[0]);
    ASSERT_TRUE(pg);
    EXPECT_EQ(pg->getName(), "photons");
    const int64_t kept = dm->metaValue<int64_t>("dump_points");
    EXPECT_EQ(int64_t(openvdb::points::pointCount(pg->tree())), kept);
    EXPECT_LE(kept, 10000);
    EXPECT_GT(kept, 10000 / 2);  // the smallest power-of-two stride that fits
    const auto desc = pg->tree().cbeginLeaf()->attributeSet().descriptor();
    for (const char* a : {"P", "N", "power", "bounce"})
        EXPECT_NE(desc.find(a), openvdb::points::AttributeSet::INVALID_POS) << a;
    std::ifstream in(dir.path("s.json"));
    auto st = nlohmann::json::parse(in);
    EXPECT_EQ(st["photon_dump"]["points"].get<int64_t>(), kept);
    EXPECT_EQ(st["photon_dump"]["total_hits"].get<uint64_t>(), st["hits_splatted"].get<uint64_t>());
    EXPECT_EQ(dm->metaValue<int64_t>("dump_total_hits"), st["hits_splatted"].get<int64_t>());
    EXPECT_EQ(dm->metaValue<int64_t>("dump_dropped"), st["hits_splatted"].get<int64_t>() - kept);
    EXPECT_EQ(dm->metaValue<double>("dump_power_scale"),
              double(dm->metaValue<int64_t>("dump_stride")));

    // Houdini naming and half floats; the result still renders from --cache.
    CmdResult h =
        run("bake " + scene + " -o " + dir.path("h.vdb") +
                " --resolution 32 --photons 2e4 --seed 4" + " --grid-style houdini --half --quiet",
            dir);
    ASSERT_EQ(h.code, 0) << h.err;
    auto hg = readVdb(dir.path("h.vdb"), &meta);
    EXPECT_NE(gridNamed(*hg, "Cd"), nullptr);
    EXPECT_NE(gridNamed(*hg, "emission"), nullptr);  // the same radiance grid in every style
    EXPECT_EQ(gridNamed(*hg, "color"), nullptr);
    EXPECT_EQ(meta->metaValue<std::string>("grid_style"), "houdini");
    EXPECT_TRUE(meta->metaValue<bool>("half_float"));
    EXPECT_LT(std::filesystem::file_size(dir.path("h.vdb")),
              std::filesystem::file_size(dir.path("b.vdb")));
    CmdResult r =
        run("render " + scene + " --cache " + dir.path("h.vdb") + " -o " + dir.path("h.png") +
                " --mode direct --width 16 --height 16 --spp 1 --quiet",
            dir);
    EXPECT_EQ(r.code, 0) << r.err;
}

TEST(CliErrors, BadGridStyle) {
    expectFailure("bake @tri.obj -o @out.vdb --grid-style maya", 2,
                  "vdb_bake: error: --grid-style: unknown style 'maya' (use blender or houdini)");
    expectFailure("voxelize @tri.obj -o @out.vdb --grid-style Houdini", 2,
                  "--grid-style: unknown style 'Houdini' (use blender or houdini)");
}
TEST(CliErrors, BadDumpLimit) {
    for (const char* v : {"0", "-5", "2.5", "1e10"})
        expectFailure("bake " + test::cornellScenePath() +
                          " -o @out.vdb --dump-photons @p.vdb --dump-limit " + v,
                      2, "vdb_bake: error: --dump-limit: must be a whole number in [1, 1e9]");
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --dump-limit 100", 2,
                  "--dump-limit: only with --dump-photons");
}
TEST(CliErrors, DumpPathUnwritable) {
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --dump-photons @nodir/p.vdb",
                  1, "@nodir/p.vdb: directory '@nodir' does not exist");
}
TEST(CliErrors, DumpPathIsTheOutput) {
    expectFailure("bake " + test::cornellScenePath() + " -o @out.vdb --dump-photons @out.vdb", 2,
                  "--dump-photons: @out.vdb is also the file given to -o");
}
TEST(CliErrors, DumpWithKdTreeBackend) {
    expectFailure("bake " + test::cornellScenePath() +
                      " -o @out.vdb --cache-backend kdtree-knn --dump-photons @p.vdb",
                  2,
                  "--dump-photons: only with the octree backend (a kdtree-knn bake writes its "
                  "photons as points to -o already)");
    expectFailure(
        "bake " + test::cornellScenePath() + " -o @out.vdb --cache-backend kdtree-1nn --half", 2,
        "--cache-backend kdtree-1nn: --grid-style/--half apply to the octree backend only");
}
TEST(CliErrors, DumpOverMemoryLimit) {
    expectFailure("bake " + test::cornellScenePath() +
                      " -o @out.vdb --dump-photons @p.vdb --dump-limit 1e9 --memory-limit 2G",
                  1, "photon dump of <= 1000000000 hits ");
}

// Issue #15: a flag's "unset" value given on purpose is out of range, never the default.
TEST(CliErrors, UnsetSentinelValuesGivenExplicitlyAreErrors) {
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 0", 2,
                  "--resolution: must be in [2, 32768], got 0");
    expectFailure("voxelize @tri.obj -o @out.vdb --voxel-size 0", 2,
                  "--voxel-size: must be a positive finite number");
    expectFailure("voxelize @tri.obj -o @out.vdb --voxel-size nan", 2,
                  "--voxel-size: must be a positive finite number");
    expectFailure("bake @tri.obj -o @out.vdb --radius 0", 2, "--radius: must be > 0");
    expectFailure("bake @tri.obj -o @out.vdb --radius inf", 2,
                  "--radius: must be a positive finite number");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --fov 0", 2,
                  "--fov: must be in (0, 180) degrees");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --fov nan", 2,
                  "--fov: must be in (0, 180) degrees");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --filter mip --mip-bias nan",
                  2, "--mip-bias: must be in [-16, 16] levels");
    expectFailure("bake @tri.obj -o @out.vdb --dump-photons @p.vdb --dump-limit 0", 2,
                  "--dump-limit: must be a whole number in [1, 1e9]");
    expectFailure("inspect @text.vdb --slice z=@0 -o @out.png --width 0", 2,
                  "--width: must be in [1, 16384]");
}
TEST(CliErrors, NegativeOrHugeCountsAreErrors) {
    expectFailure("bake @tri.obj -o @out.vdb --seed -1", 2, "--seed: must be a whole number >= 0");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --seed -3", 2,
                  "--seed: must be a whole number >= 0");
    expectFailure("voxelize @tri.obj -o @out.vdb --threads 100000", 2,
                  "--threads: at most 65536, got 100000");
    expectFailure("bake @tri.obj -o @out.vdb --photons 1e300", 2,
                  "--photons: at most 2^40 photons per bake");
    expectFailure("bake @tri.obj -o @out.vdb --photons inf", 2,
                  "--photons: must be a whole number >= 1");
    expectFailure("voxelize @tri.obj -o @out.vdb --voxel-size inf", 2,
                  "--voxel-size: must be a positive finite number");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --knn 0", 2,
                  "--knn: must be in [1, 100000]");
    expectFailure("bake @tri.obj -o @out.vdb --photons nan", 2,
                  "--photons: must be a whole number >= 1");
}
// A camera far outside float range or NaN used to reach Embree, whose assertion aborted.
TEST(CliErrors, NonFiniteCameraIsAnError) {
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --eye nan,0,0 --target 0,0,0", 2,
        "--eye: expected x,y,z (3 finite decimal numbers), got 'nan,0,0'");
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --eye 1e300,0,0 --target 0,0,0 --mode path",
                  2, "--eye: coordinates must be finite and within 1e11 world units");
    expectFailure("render " + test::cornellScenePath() +
                      " -o @out.png --eye 0,0,-800 --target 0,0,0 --up 0,1,1e12",
                  2, "--up: coordinates must be finite and within 1e11 world units");
    // Every component given, nothing after the last.
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --eye 5,,0,1 --target 0,0,0",
                  2, "--eye: expected x,y,z (3 finite decimal numbers), got '5,,0,1'");
    expectFailure(
        "render " + test::cornellScenePath() + " -o @out.png --eye 0,0,-800, --target 0,0,0", 2,
        "--eye: expected x,y,z (3 finite decimal numbers), got '0,0,-800,'");
}
// The in-memory bake's flags do nothing with --cache or in path mode.
TEST(CliErrors, InMemoryBakeFlagsWithACacheOrInPathMode) {
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --cache " + seedCache() +
                      " --photons 5",
                  2,
                  "--photons: applies to the in-memory bake; " + seedCache() + " is baked already");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --cache " + seedCache() +
                      " --resolution 32",
                  2, "--resolution: applies to the in-memory bake; ");
    expectFailure("render " + test::cornellScenePath() + " -o @out.png --mode path --radius 3", 2,
                  "--radius: path mode bakes nothing");
}

// An output path equal to an input would destroy the input (bake s.obj -o s.obj used to overwrite
// the scene): refused before any work, the input untouched.
TEST(CliErrors, OutputOverAnInputIsRefused) {
    test::TempDir dir;
    const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    dir.write("tri.obj", tri);
    dir.write("s.json", "{\"meshes\": [{\"file\": \"tri.obj\"}]}\n");
    const std::string seed = readAll(seedCache());
    dir.write("c.vdb", seed);
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        // (-o over the scene or a mesh is refused by its extension first:
        // CliErrors.OutputExtensionsAreChecked.)
        {"voxelize @tri.obj -o @tri.obj", "-o: @tri.obj must end in .vdb"},
        {"voxelize @tri.obj -o @v.vdb --stats @tri.obj",
         "--stats: @tri.obj is also the scene file"},
        {"bake @s.json -o @b.vdb --stats @s.json", "--stats: @s.json is also the scene file"},
        {"bake @s.json -o @b.vdb --stats @tri.obj",
         "--stats: @tri.obj is also a mesh file of the scene"},
        {"bake @s.json -o @b.vdb --stats @b.vdb", "--stats: @b.vdb is also the file given to -o"},
        {"render " + test::cornellScenePath() + " --cache @c.vdb -o @o.png --stats @c.vdb",
         "--stats: @c.vdb is also the --cache input"},
        {"render @s.json --eye 0,0,3 --target 0,0,0 --mode path -o @o.exr --stats @o.exr",
         "--stats: @o.exr is also the file given to -o"},
    };
    for (const auto& c : cases) {
        std::string a = c.args, m = c.message;
        for (size_t pos; (pos = a.find("@")) != std::string::npos;) a.replace(pos, 1, dir.path(""));
        for (size_t pos; (pos = m.find("@")) != std::string::npos;) m.replace(pos, 1, dir.path(""));
        CmdResult r = run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_NE(r.err.find(m), std::string::npos)
            << a << "\nstderr: " << r.err << "\nexpected: " << m;
        EXPECT_EQ(readAll(dir.path("tri.obj")), tri) << a;
        EXPECT_EQ(readAll(dir.path("c.vdb")), seed) << a;
        EXPECT_FALSE(test::fileExists(dir.path("b.vdb"))) << a;
    }
    // A slice written over the file it shows.
    dir.write("c.exr", "not read");
    CmdResult r =
        run("inspect " + dir.path("c.exr") + " --slice z=@0 --raw -o " + dir.path("c.exr"), dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("-o: " + dir.path("c.exr") + " is also the inspected file"),
              std::string::npos)
        << r.err;
}

// A cache, dump or shard written under another extension is a file no client opens as what it is
// (`bake -o out.png` wrote a VDB named out.png): refused by flag before any work, no file.
TEST(CliErrors, OutputExtensionsAreChecked) {
    test::TempDir dir;
    dir.write("tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("s.json",
              "{\"meshes\": [{\"file\": \"tri.obj\"}], "
              "\"point_lights\": [{\"position\": [0.2, 0.2, 1], \"power\": 10}]}\n");
    auto at = [&](std::string t) {
        for (size_t pos; (pos = t.find("@")) != std::string::npos;) t.replace(pos, 1, dir.path(""));
        return t;
    };
    ASSERT_EQ(
        run(at("bake @s.json --resolution 16 --photons 2000 --shard-index 0/1 --shard @a.vdbshard"),
            dir)
            .code,
        0);
    struct Case {
        std::string args, message;
    };
    const std::vector<Case> cases = {
        {"voxelize @tri.obj -o @c.png",
         "-o: @c.png must end in .vdb (the cache is an OpenVDB file)"},
        {"bake @s.json --photons 1000 -o @c.exr",
         "-o: @c.exr must end in .vdb (the cache is an OpenVDB file)"},
        {"bake @s.json --photons 1000 -o @c.vdb --dump-photons @d.ply",
         "--dump-photons: @d.ply must end in .vdb (the dump is an OpenVDB points file)"},
        {"bake @s.json --photons 1000 --shard-index 0/2 --shard @c.vdb",
         "--shard: @c.vdb must end in .vdbshard (a photon shard, read by `vdb_bake merge`)"},
        {"merge @a.vdbshard -o @c.vdbshard",
         "-o: @c.vdbshard must end in .vdb (the merged cache is an OpenVDB file)"},
        {"merge @a.vdbshard --partial -o @c.vdb",
         "-o: @c.vdb must end in .vdbshard (with --partial the merge writes a photon shard)"},
        // A name that is only the extension (a hidden file's name, without one).
        {"voxelize @tri.obj -o @.vdb",
         "-o: @.vdb has no file name before .vdb (the cache is an OpenVDB file)"},
        {"bake @s.json --photons 1000 --shard-index 0/2 --shard @.VDBSHARD",
         "--shard: @.VDBSHARD has no file name before .vdbshard (a photon shard, read by `vdb_bake "
         "merge`)"},
    };
    for (const auto& c : cases) {
        const std::string a = at(c.args), m = at(c.message);
        CmdResult r = run(a, dir);
        EXPECT_EQ(r.code, 2) << a << "\n" << r.err;
        EXPECT_EQ(r.err, "vdb_bake: error: " + m + "\n") << a;
        for (const char* f :
             {"c.png", "c.exr", "c.vdb", "c.vdbshard", "d.ply", ".vdb", ".VDBSHARD"})
            EXPECT_FALSE(test::fileExists(dir.path(f))) << a << ": " << f;
    }
    // Any letter case of the extension is accepted.
    EXPECT_EQ(run(at("voxelize @tri.obj --resolution 8 -o @c.VDB"), dir).code, 0);
}

// voxelize --stats: the same writer as bake and render; the counts match the printed summary.
TEST(Cli, VoxelizeWritesStats) {
    test::TempDir dir;
    CmdResult v = run("voxelize " + test::cornellScenePath() + " -o " + dir.path("v.vdb") +
                          " --resolution 24 --mip-levels 2 --stats " + dir.path("v.json"),
                      dir);
    ASSERT_EQ(v.code, 0) << v.err;
    std::ifstream in(dir.path("v.json"));
    const auto st = nlohmann::json::parse(in);
    EXPECT_EQ(st["triangles"], 32);
    EXPECT_EQ(st["resolution"], 24);
    EXPECT_EQ(st["mip_levels"], 2);
    EXPECT_EQ(st["file_bytes"].get<uint64_t>(),
              uint64_t(std::filesystem::file_size(dir.path("v.vdb"))));
    EXPECT_NE(v.out.find("  " + std::to_string(st["voxels"].get<uint64_t>()) + " voxels, " +
                         std::to_string(st["clusters"].get<uint64_t>()) + " clusters"),
              std::string::npos)
        << v.out;
    EXPECT_GT(st["seconds"]["total"].get<double>(), 0.0);
    expectFailure("voxelize @tri.obj -o @out.vdb --stats @out.vdb", 2,
                  "--stats: @out.vdb is also the file given to -o");
}

// Issue #16 (the flag class): numbers are decimal whatever their type (CLI11 read 010 as octal
// for integers and as 10 for floats, 0x10 as hex, and clamped an unsigned overflow), and an
// empty value is an error, never "unset".
TEST(CliErrors, NumbersAreDecimalAndValuesAreNeverEmpty) {
    const std::string scene = test::cornellScenePath();
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 0x10", 2,
                  "--resolution: expected a whole decimal number, got '0x10'");
    expectFailure("voxelize @tri.obj -o @out.vdb --threads 1.5", 2,
                  "--threads: expected a whole decimal number, got '1.5'");
    expectFailure("bake @tri.obj -o @out.vdb --seed 18446744073709551616", 2,
                  "--seed: '18446744073709551616' is out of range");
    // Past an int but within 64 bits (sweep 19: CLI11's "Could not convert: --resolution =
    // 4294967296 (see --help)", and inspect's "--width: 1 required INT:[1, 16384] missing").
    expectFailure("voxelize @tri.obj -o @out.vdb --resolution 4294967296", 2,
                  "vdb_bake: error: --resolution: '4294967296' is out of range");
    expectFailure("render " + scene + " -o @out.png --spp -2147483649", 2,
                  "vdb_bake: error: --spp: '-2147483649' is out of range");
    expectFailure("voxelize @tri.obj -o @out.vdb --threads 2147483648", 2,
                  "vdb_bake: error: --threads: '2147483648' is out of range");
    expectFailure("bake @tri.obj -o @out.vdb --seed ''", 2, "--seed: must not be empty");
    expectFailure("bake @tri.obj -o @out.vdb --grid-style=", 2,
                  "vdb_bake: error: --grid-style: must not be empty");
    expectFailure("render " + scene + " -o @out.png --mode=", 2,
                  "vdb_bake: error: --mode: must not be empty");
    expectFailure("bake @tri.obj -o @out.vdb --memory-limit ''", 2,
                  "--memory-limit: must not be empty");
    expectFailure("bake @tri.obj -o @out.vdb --stats ''", 2, "--stats: must not be empty");
    expectFailure("render " + scene + " -o @out.png --cache ''", 2, "--cache: must not be empty");
    expectFailure("render " + scene + " -o @out.png --camera ''", 2, "--camera: must not be empty");
    expectFailure("render " + scene + " -o @out.png --fov ''", 2, "--fov: must not be empty");
    expectFailure("render " + scene + " -o @out.png --fov 0x1p3", 2,
                  "--fov: expected a decimal number, got '0x1p3'");
    expectFailure("render " + scene + " -o @out.png --eye 1,2,x --target 0,0,0", 2,
                  "--eye: expected x,y,z (3 finite decimal numbers), got '1,2,x'");
    // A leading zero is decimal for integers too, as it always was for floats.
    test::TempDir dir;
    CmdResult v = run("voxelize " + scene + " -o " + dir.path("v.vdb") +
                          " --resolution 010 --threads 01 --stats " + dir.path("v.json"),
                      dir);
    ASSERT_EQ(v.code, 0) << v.err;
    std::ifstream in(dir.path("v.json"));
    EXPECT_EQ(nlohmann::json::parse(in)["resolution"], 10);
}

// Issue #16: a render that would silently ignore its cache, or render black from one.
TEST(CliErrors, RenderRefusesCachesItCannotUse) {
    const std::string scene = test::cornellScenePath();
    expectFailure("render " + scene + " -o @out.png --mode path --cache @missing.vdb", 2,
                  "--cache: path mode does not read a cache");
    test::TempDir dir;
    CmdResult v =
        run("voxelize " + scene + " -o " + dir.path("unlit.vdb") + " --resolution 16 --quiet", dir);
    ASSERT_EQ(v.code, 0) << v.err;
    CmdResult r = run("render " + scene + " --cache " + dir.path("unlit.vdb") + " -o " +
                          dir.path("r.png") + " --width 8 --height 8 --spp 1 --gather-rays 2",
                      dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_NE(r.err.find(dir.path("unlit.vdb") +
                         ": an unlit cache (voxelized, no photons traced); bake it with "
                         "`vdb_bake bake`"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(test::fileExists(dir.path("r.png")));
}

}  // namespace
}  // namespace vdb_bake

namespace vdb_bake {
namespace {

// `vdb_bake export` (pipeline/export_job.h): each format written from one Cornell bake, and the
// refusals by message with nothing written.
class CliExport : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        dir = new test::TempDir;
        const CmdResult r = run("bake " + test::cornellScenePath() + " -o " + dir->path("c.vdb") +
                                    " --resolution 32 --photons 2e4 --quiet",
                                *dir);
        ASSERT_EQ(r.code, 0) << r.err;
        const CmdResult k = run("bake " + test::cornellScenePath() + " -o " + dir->path("k.vdb") +
                                    " --cache-backend kdtree-knn --photons 2e4 --quiet",
                                *dir);
        ASSERT_EQ(k.code, 0) << k.err;
    }
    static void TearDownTestSuite() { delete dir; }
    static std::string bake() { return dir->path("c.vdb"); }
    static test::TempDir* dir;
};
test::TempDir* CliExport::dir = nullptr;

std::string head(const std::string& path, size_t n) {
    std::ifstream in(path, std::ios::binary);
    std::string s(n, '\0');
    in.read(s.data(), std::streamsize(n));
    s.resize(size_t(in.gcount()));
    return s;
}

TEST_F(CliExport, WritesEachFormatWithStats) {
    const std::string scene = test::cornellScenePath();
    const CmdResult g = run("export " + bake() + " " + scene + " -o " + dir->path("lit.glb") +
                                " --stats " + dir->path("g.json"),
                            *dir);
    ASSERT_EQ(g.code, 0) << g.err;
    EXPECT_EQ(head(dir->path("lit.glb"), 4), "glTF");
    std::ifstream gs(dir->path("g.json"));
    const auto st = nlohmann::json::parse(gs);
    EXPECT_EQ(st["format"], "glb");
    EXPECT_EQ(st["input_triangles"], 32);
    EXPECT_GT(st["output_triangles"].get<int>(), 32);  // the light varies across the walls
    EXPECT_EQ(st["tolerance"], 0.05);
    EXPECT_EQ(st["filter"], "trilinear");
    EXPECT_GT(st["gltf"]["light_scale"].get<double>(), 0.0);
    const CmdResult u = run("export " + bake() + " " + scene + " -o " + dir->path("lit.usda") +
                                " --no-refine --filter nearest --quiet",
                            *dir);
    ASSERT_EQ(u.code, 0) << u.err;
    EXPECT_EQ(head(dir->path("lit.usda"), 10), "#usda 1.0\n");
    const CmdResult n =
        run("export " + bake() + " -o " + dir->path("c.nvdb") + " --stats " + dir->path("n.json"),
            *dir);
    ASSERT_EQ(n.code, 0) << n.err;
    EXPECT_NE(n.out.find("NanoVDB: "), std::string::npos) << n.out;
    std::ifstream ns(dir->path("n.json"));
    EXPECT_EQ(nlohmann::json::parse(ns)["nanovdb"]["voxels"].get<int64_t>() > 0, true);
}

TEST_F(CliExport, RefusesBadRequestsByNameAndWritesNothing) {
    const std::string scene = test::cornellScenePath();
    test::TempDir other;
    other.write("m.mtl", "newmtl l\nKd 0.5 0.5 0.5\nKe 1 1 1\n");
    other.write("lit.obj", "mtllib m.mtl\nusemtl l\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    struct Case {
        std::string args;
        int code;
        std::string message;
    };
    const std::string out = dir->path("refused.glb");
    const std::vector<Case> cases = {
        {"export " + bake() + " -o " + out, 2,
         "scene: .glb exports the scene's meshes: give the scene the bake lights"},
        {"export " + bake() + " " + scene + " -o " + dir->path("x.obj"), 2,
         "-o " + dir->path("x.obj") + ": no export format ends in '.obj'; known: .glb"},
        {"export " + bake() + " " + scene + " -o " + dir->path("x.gltf"), 2,
         "write binary glTF (.glb), one self-contained file"},
        {"export " + bake() + " -o " + dir->path("x.nvdb") + " --tolerance 0.1", 2,
         "--tolerance: applies to the mesh exports (.glb, .usda), not .nvdb"},
        {"export " + bake() + " " + scene + " -o " + out + " --tolerance 0", 2,
         "--tolerance 0: must be a finite number > 0"},
        {"export " + bake() + " " + scene + " -o " + out + " --max-triangles 0", 2,
         "--max-triangles 0: must be in [1, 2147483648]"},
        {"export " + bake() + " " + scene + " -o " + out + " --filter mip", 2,
         "--filter mip: an export reads the cache nearest or trilinear"},
        {"export " + bake() + " " + other.path("lit.obj") + " -o " + out, 1,
         bake() + ": cache was baked from a different scene"},
        {"export " + dir->path("k.vdb") + " -o " + dir->path("x.nvdb"), 1, dir->path("k.vdb")},
        {"export " + dir->path("missing.vdb") + " " + scene + " -o " + out, 1,
         dir->path("missing.vdb") + ": no such file"},
        {"export " + bake() + " " + scene + " -o " + bake(), 2, "-o " + bake()},
        {"export " + bake() + " " + scene + " -o " + dir->path("no/such/dir.glb"), 1,
         "does not exist"},
        {"export " + bake() + " " + scene + " -o " + out + " --stats " + scene, 2,
         "--stats: " + scene + " is also the scene file"},
        {"export " + bake() + " " + scene + " -o " + out + " --memory-limit 1G", 2,
         "--memory-limit"},
        {"export " + bake() + " " + scene + " -o " + out + " --lightmap-size 2", 2,
         "--lightmap-size 2: must be in [4, 8192] texels per side"},
        {"export " + bake() + " " + scene + " -o " + out + " --lightmap-size 64 --no-lightmap", 2,
         "--lightmap-size: contradicts --no-lightmap"},
        {"export " + bake() + " " + scene + " -o " + dir->path("x.usda") + " --no-lightmap", 2,
         "--no-lightmap: applies to the glTF export (.glb), not .usda"},
        {"export " + bake() + " -o " + dir->path("x.nvdb") + " --lightmap-size 64", 2,
         "--lightmap-size: applies to the glTF export (.glb), not .nvdb"},
    };
    for (const Case& c : cases) {
        const CmdResult r = run(c.args, *dir);
        EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << "\n" << r.err;
        EXPECT_FALSE(test::fileExists(out)) << c.args;
        EXPECT_FALSE(test::fileExists(dir->path("x.nvdb"))) << c.args;
    }
}

}  // namespace
}  // namespace vdb_bake
