// The limits of issue #16, by message: coordinates Embree's float arithmetic cannot take, light
// power that overflows float, voxel sizes OpenVDB refuses, a photon radius wider than the grid,
// flags that do not apply, duplicate JSON keys, inputs that are not regular files, an image
// larger than the machine, metadata that is not UTF-8. Each refusal is one line with the exit
// code (1 input, 2 usage) and leaves no file; the legal neighbours of each limit still work.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <sys/stat.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_bake/render/image_io.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;
using Files = std::map<std::string, std::string>;

// A unit cube's worth of scene: an emissive triangle (material l, radiance 1) at z = 1 facing
// down onto a floor triangle at z = 0.
const char* kLitObj =
    "mtllib l.mtl\nv 0 0 1\nv 0 1 1\nv 1 0 1\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
    "usemtl l\nf 1 2 3\nusemtl f\nf 4 5 6\n";
const char* kLitMtl = "newmtl l\nKd 0.5 0.5 0.5\nKe 1 1 1\nnewmtl f\nKd 0.5 0.5 0.5\n";

std::string expand(std::string s, const test::TempDir& dir) {
    for (size_t pos; (pos = s.find('@')) != std::string::npos;) s.replace(pos, 1, dir.path(""));
    return s;
}

size_t entryCount(const test::TempDir& dir) {
    size_t n = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path(""))) ++n;
    return n;
}

// Writes @p files (plus t.obj and l.mtl) into a new directory, runs @p args ('@' = that
// directory) and checks exit @p code, the one stderr line "vdb_bake: error: MESSAGE" and that
// nothing was added to the directory.
void expectRefused(const std::string& args, int code, const std::string& message, Files files = {}) {
    test::TempDir dir;
    files.emplace("t.obj", kLitObj);
    files.emplace("l.mtl", kLitMtl);
    for (const auto& [name, text] : files) dir.write(name, text);
    const size_t before = entryCount(dir);
    const CmdResult r = run(expand(args, dir), dir);
    EXPECT_EQ(r.code, code) << args << "\n" << r.err;
    EXPECT_EQ(r.err, "vdb_bake: error: " + expand(message, dir) + "\n") << args;
    // Nothing that reads as a start before the refusal (sweep 19: "baking t.obj: ..." on stdout,
    // then a --radius error).
    EXPECT_EQ(r.out, "") << args;
    EXPECT_EQ(entryCount(dir), before) << args << ": left a file";
}

std::string scene(const std::string& extra) {
    return R"({"meshes": [{"file": "t.obj"}])" + extra + "}";
}

// ---- light power ----

TEST(Limits, PointLightsBeyondTheCoordinateLimitOrFloatPower) {
    expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: point_lights[0].position: must be within 1e11 world units",
                  {{"s.json", scene(R"(, "point_lights": [{"position": [1e300, 0, 0], "power": 1}])")}});
    expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: point_lights[0].position: must be within 1e11 world units",
                  {{"s.json", scene(R"(, "point_lights": [{"position": [0, 2e11, 0], "power": 1}])")}});
    expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: point_lights[0].power: must be a power in [0, 1e+30] W",
                  {{"s.json", scene(R"(, "point_lights": [{"position": [0, 1, 0], "power": [1e300, 1, 1]}])")}});
    expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: point_lights[0].power: must be a power in [0, 1e+30] W",
                  {{"s.json", scene(R"(, "point_lights": [{"position": [0, 1, 0], "power": 3e38}])")}});
}

TEST(Limits, EmissionBeyondFloatIsRefusedFromEveryFormat) {
    expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: meshes[0].materials.l.emission: must be a radiance in [0, 1e+30] W/(sr m^2)",
                  {{"s.json", R"({"meshes": [{"file": "t.obj", "materials": {"l": {"emission": [1e39, 1, 1]}}}]})"}});
    expectRefused("bake @big.obj -o @out.vdb --resolution 16", 1,
                  "@big.obj: material 'hot': emission 3e+38 is not a radiance in [0, 1e+30] W/(sr m^2)",
                  {{"big.obj", "mtllib big.mtl\nusemtl hot\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"},
                   {"big.mtl", "newmtl hot\nKd 0.5 0.5 0.5\nKe 3e38 1 1\n"}});
    // glTF (emissiveFactor x KHR_materials_emissive_strength): ImportErrors.GltfEmissionBeyondTheLimit.
}

TEST(Limits, TotalPowerBeyondTheLimitNamesThePower) {
    // Radiance 1e29 on 5e9 units^2 at 1 m per unit: pi * 1e29 * 5e9 W ~ 1.6e39 W.
    expectRefused("bake @wide.obj -o @out.vdb --resolution 16", 1,
                  "@wide.obj: the lights emit 1.57e+39 W in total, more than 1e+30 W (lower the emission or "
                  "the scene's scale)",
                  {{"wide.obj", "mtllib w.mtl\nusemtl w\nv 0 0 0\nv 1e5 0 0\nv 0 1e5 0\nf 1 2 3\n"},
                   {"w.mtl", "newmtl w\nKd 0.5 0.5 0.5\nKe 1e29 1e29 1e29\n"}});
}

TEST(Limits, MetersPerUnitOutOfRange) {
    for (const char* v : {"1e300", "1e7", "1e-7"})
        expectRefused("bake @s.json -o @out.vdb --resolution 16", 1,
                      "@s.json: meters_per_unit: must be in [1e-06, 1e+06] (micrometre to 1000 km units)",
                      {{"s.json", scene(std::string(R"(, "meters_per_unit": )") + v)}});
}

// ---- scene JSON ----

TEST(Limits, DuplicateJsonKeysAreRefusedWhereTheyAre) {
    expectRefused("voxelize @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: top level: duplicate key 'meters_per_unit' (only one may be given)",
                  {{"s.json", R"({"meters_per_unit": 1, "meshes": [{"file": "t.obj"}], "meters_per_unit": 2})"}});
    expectRefused("voxelize @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: meshes[]: duplicate key 'file' (only one may be given)",
                  {{"s.json", R"({"meshes": [{"file": "t.obj", "file": "u.obj"}]})"}});
    expectRefused("voxelize @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: meshes[].material: duplicate key 'albedo' (only one may be given)",
                  {{"s.json", R"({"meshes": [{"file": "t.obj", "material": {"albedo": 0.1, "albedo": 0.9}}]})"}});
}

TEST(Limits, ANulInAFileNameIsRefused) {
    expectRefused("voxelize @s.json -o @out.vdb --resolution 16", 1,
                  "@s.json: meshes[0].file: contains a NUL character",
                  {{"s.json", R"({"meshes": [{"file": "t.obj\u0000.png"}]})"}});
}

TEST(Limits, InputsMustBeRegularFiles) {
    test::TempDir dir;
    const std::string ply = dir.path("zero.ply");
    std::filesystem::create_symlink("/dev/zero", ply);
    const CmdResult r = run("bake " + ply + " -o " + dir.path("out.vdb"), dir);
    EXPECT_EQ(r.code, 1);
    EXPECT_EQ(r.err, "vdb_bake: error: " + ply +
                         ": not a regular file (a device, FIFO or socket); scene and mesh files must be "
                         "regular files\n");
    EXPECT_EQ(entryCount(dir), 1u);
}

// A cache read from a FIFO (inspect, render --cache, and Python's Cache.load) waited in open(2)
// for a writer that never came: no error, and Python's Ctrl-C could not stop it (issue #28's
// sweep). Caches, dumps and shards are refused unless they are regular files.
TEST(Limits, ACacheThatIsAFifoIsRefusedAtOnce) {
    test::TempDir dir;
    const std::string fifo = dir.path("c.vdb");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const std::string message = "vdb_bake: error: " + fifo +
                                ": not a regular file (a device, FIFO or socket); .vdb files must be regular files";
    for (const auto& args : std::vector<std::vector<std::string>>{
             {"inspect", fifo},
             {"inspect", fifo, "--json"},
             {"inspect", fifo, "--slice", "y=@1", "-o", dir.path("s.png")},
             {"render", test::cornellScenePath(), "--cache", fifo, "-o", dir.path("r.png"), "--width", "4",
              "--height", "4"}}) {
        const CmdResult r = test::runArgs(args, dir.path(""), 20.0);
        EXPECT_FALSE(r.timedOut) << args[0] << ": still waiting for a writer after 20 s";
        EXPECT_EQ(r.code, 1) << args[0] << ": " << r.err;
        EXPECT_EQ(r.err, message + "\n") << args[0];
    }
    EXPECT_EQ(entryCount(dir), 1u);  // the FIFO only
}

// ---- voxels and photons ----

TEST(Limits, VoxelSizesOpenVdbCannotTake) {
    expectRefused("bake @tiny.obj -o @out.vdb --resolution 32", 1,
                  "@tiny.obj: the scene is 1e-09 world units wide, so at --resolution 32 a voxel would be "
                  "3.22581e-11, below OpenVDB's smallest (~1.45e-5): scale the scene up (a JSON transform "
                  "\"scale\") or lower --resolution",
                  {{"tiny.obj", "mtllib l.mtl\nusemtl l\nv 0 0 0\nv 1e-9 0 0\nv 0 1e-9 0\nf 1 2 3\n"}});
    expectRefused("voxelize @t.obj -o @out.vdb --voxel-size 1e-5", 2,
                  "--voxel-size 1e-05: below OpenVDB's smallest voxel (~1.45e-5 world units)");
    expectRefused("bake @t.obj -o @out.vdb --voxel-size 1e300", 2,
                  "--voxel-size 1e+300 gives 1 voxel along the longest axis (min 2): @t.obj is 1 world units wide");
    // The smallest voxel OpenVDB takes works.
    test::TempDir dir;
    dir.write("t.obj", "v 0 0 0\nv 1e-4 0 0\nv 0 1e-4 0\nf 1 2 3\n");
    const CmdResult ok = run("voxelize " + dir.path("t.obj") + " -o " + dir.path("v.vdb") + " --voxel-size 1.5e-5", dir);
    EXPECT_EQ(ok.code, 0) << ok.err;
}

// The --stats of `bake` of the lit triangle with @p flags (it must succeed; {} when it does not).
nlohmann::json litBakeStats(const std::string& flags) {
    test::TempDir dir;
    dir.write("t.obj", kLitObj);
    dir.write("l.mtl", kLitMtl);
    const CmdResult ok = run("bake " + dir.path("t.obj") + " -o " + dir.path("b.vdb") + " " + flags +
                                 " --stats " + dir.path("s.json"),
                             dir);
    EXPECT_EQ(ok.code, 0) << flags << "\n" << ok.err;
    if (ok.code != 0) return nlohmann::json::object();
    std::ifstream in(dir.path("s.json"));
    return nlohmann::json::parse(in);
}

TEST(Limits, APhotonRadiusWiderThanTheGridIsRefused) {
    expectRefused("bake @t.obj -o @out.vdb --resolution 16 --radius 1e15", 2,
                  "--radius 1e+15: wider than the grid (1.06667 world units along its longest axis); a kernel "
                  "that wide blurs all lighting into one value");
    expectRefused("bake @t.obj -o @out.vdb --radius 2147483648 --cache-backend kdtree-knn", 2,
                  "--radius 2.14748e+09: wider than the grid (1 world units along its longest axis); a kernel "
                  "that wide blurs all lighting into one value");
    expectRefused("render @t.obj -o @out.png --eye 0.3,0.3,2 --target 0.3,0.3,0 --resolution 16 --radius 5", 2,
                  "--radius 5: wider than the grid (1.06667 world units along its longest axis); a kernel that "
                  "wide blurs all lighting into one value");
    // As wide as the grid is allowed: the cache is lit everywhere.
    const nlohmann::json st = litBakeStats("--resolution 16 --photons 1e3 --radius 1");
    EXPECT_GT(st.value("cluster_updates", uint64_t(0)), 0u) << st.dump();
}

TEST(Limits, APhotonRadiusUnderHalfAVoxelIsRefused) {
    // The kernel h = radius + voxel/2; under one voxel a hit can fall between the voxel records
    // around it (issue #28: 21 % of the hits reached none, the cache 12.5 % dark, exit 0). At
    // --resolution 16 the 1-unit scene's voxel is 1/15, so the least radius is 1/30.
    const std::string msg =
        "--radius 0.03: narrower than half a voxel (voxel 0.0666667 world units), so a photon hit can "
        "miss every voxel around it; give at least 0.0333334, or no radius (automatic)";
    expectRefused("bake @t.obj -o @out.vdb --resolution 16 --radius 0.03", 2, msg);
    expectRefused("render @t.obj -o @out.png --eye 0.3,0.3,2 --target 0.3,0.3,0 --resolution 16 --radius 0.03",
                  2, msg);
    expectRefused("bake @t.obj -o @out.vdb --resolution 16 --radius 5e-324 --target-error 0.5", 2,
                  "--radius 4.94066e-324: narrower than half a voxel (voxel 0.0666667 world units), so a "
                  "photon hit can miss every voxel around it; give at least 0.0333334, or no radius "
                  "(automatic)");
    // The value the message gives is accepted, and every hit reaches a receiver.
    const nlohmann::json st = litBakeStats("--resolution 16 --photons 1e4 --radius 0.0333334");
    EXPECT_GT(st.value("hits_splatted", uint64_t(0)), 0u) << st.dump();
    EXPECT_EQ(st.value("hits_without_receiver", ~uint64_t(0)), 0u) << st.dump();
    // A photon map has no voxels: a small k-NN radius cap stays allowed.
    litBakeStats("--cache-backend kdtree-knn --photons 1e3 --radius 1e-3");
}

TEST(Limits, FlagsThatDoNotApplyAreRefused) {
    expectRefused("bake @t.obj -o @out.vdb --resolution 16 --knn 5", 2,
                  "--knn: applies to the kd-tree backends (--cache-backend kdtree-knn or kdtree-1nn), not octree");
    expectRefused("render @t.obj -o @out.png --eye 0.3,0.3,2 --target 0.3,0.3,0 --knn 5", 2,
                  "--knn: applies to the kd-tree backends, not octree");
    expectRefused("render @t.obj -o @out.png --eye 0.3,0.3,2 --target 0.3,0.3,0 --knn 5 --mode path", 2,
                  "--knn: path mode uses no cache");
    expectRefused("render @t.obj -o @out.png --eye 0.3,0.3,2 --target 0.3,0.3,0 --cache-backend kdtree-knn "
                  "--resolution 16",
                  2, "--cache-backend kdtree-knn: --voxel-size/--resolution apply to the octree backend only");
}

// ---- memory ----

TEST(Limits, AnImageLargerThanTheMachineIsRefusedByItsFlags) {
    test::TempDir dir;
    dir.write("t.obj", kLitObj);
    dir.write("l.mtl", kLitMtl);
    const CmdResult r = run("render " + dir.path("t.obj") + " -o " + dir.path("out.png") +
                                " --eye 0.3,0.3,2 --target 0.3,0.3,0 --width 65536 --height 65536",
                            dir);
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(r.err.rfind("vdb_bake: error: --width/--height 65536x65536: the image needs 108 GiB, more than "
                          "this machine's memory (",
                          0),
              0u)
        << r.err;
    EXPECT_EQ(entryCount(dir), 2u);
}

TEST(Limits, MemoryLimitTakesASignLikeEveryNumber) {
    test::TempDir dir;
    dir.write("t.obj", kLitObj);
    dir.write("l.mtl", kLitMtl);
    const CmdResult r = run("voxelize " + dir.path("t.obj") + " -o " + dir.path("v.vdb") +
                                " --resolution 16 --memory-limit +4G --quiet",
                            dir);
    EXPECT_EQ(r.code, 0) << r.err;
}

// ---- inspect ----

TEST(Limits, InspectJsonEscapesMetadataThatIsNotUtf8) {
    openvdb::initialize();
    test::TempDir dir;
    auto grid = openvdb::FloatGrid::create(0.f);
    grid->setName("densit\xe9");  // Latin-1, as an older pipeline's tool wrote it
    grid->tree().setValue(openvdb::Coord(0, 0, 0), 1.f);
    openvdb::MetaMap meta;
    meta.insertMeta("artist", openvdb::StringMetadata("Ren\xe9 M\xfcller"));
    openvdb::io::File(dir.path("latin1.vdb")).write(openvdb::GridCPtrVec{grid}, meta);
    const CmdResult r = run("inspect --json " + dir.path("latin1.vdb"), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    const auto doc = nlohmann::json::parse(r.out);  // valid UTF-8 JSON
    EXPECT_EQ(doc["metadata"]["artist"], "Ren\u00e9 M\u00fcller") << r.out;
    EXPECT_EQ(doc["grids"][0]["name"], "densit\u00e9") << r.out;
}

// ---- coordinates ----

// A Cornell box 1e8 times larger (5.6e10 units, within the 1e11 limit; the size used to abort
// in Embree) renders the same image as the original: radiance does not depend on scale.
TEST(Limits, ASceneNearTheCoordinateLimitRendersLikeTheSmallOne) {
    test::TempDir dir;
    const std::string cornell = test::sourceDir() + "/data/cornell/";
    dir.write("small.json", R"({"meters_per_unit": 0.001, "meshes": [{"file": ")" + cornell + R"(cornell_box.obj"}]})");
    dir.write("large.json", R"({"meters_per_unit": 1e-6, "meshes": [{"file": ")" + cornell +
                                R"(cornell_box.obj", "transform": {"scale": 1e8}}]})");
    const std::string common = " --width 32 --height 32 --spp 2 --gather-rays 16 --resolution 32 --photons 2e4";
    const CmdResult a = run("render " + dir.path("small.json") + " -o " + dir.path("small.exr") +
                                " --eye 278,273,-800 --target 278,273,0" + common,
                            dir);
    ASSERT_EQ(a.code, 0) << a.err;
    const CmdResult b = run("render " + dir.path("large.json") + " -o " + dir.path("large.exr") +
                                " --eye 2.78e10,2.73e10,-8e10 --target 2.78e10,2.73e10,0" + common,
                            dir);
    ASSERT_EQ(b.code, 0) << b.err;
    const Image small = readImage(dir.path("small.exr")), large = readImage(dir.path("large.exr"));
    ASSERT_EQ(small.rgb.size(), large.rgb.size());
    double sa = 0, sb = 0;
    for (size_t i = 0; i < small.rgb.size(); ++i) {
        ASSERT_TRUE(std::isfinite(large.rgb[i]));
        sa += small.rgb[i];
        sb += large.rgb[i];
    }
    EXPECT_GT(sa, 0.0);
    EXPECT_NEAR(sb / sa, 1.0, 0.05);  // different float rounding, different photon paths
}


// ---- issue #28 ----

// A value exactly at a documented limit was refused as "1e+30 is not in [0, 1e+30]": the JSON
// reader checked the double 1e30, checkSceneLimits the float it became (1.0000000150e30).
TEST(Limits, AValueAtTheLimitIsAccepted) {
    test::TempDir dir;
    dir.write("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    dir.write("p.json", R"({"meshes": [{"file": "m.obj"}], "meters_per_unit": 10,
                           "point_lights": [{"position": [0.2, 0.2, 0.5], "power": 1e30}]})");
    dir.write("e.json", R"({"meshes": [{"file": "m.obj", "material": {"emission": [1e30, 1e30, 1e30]}}], "meters_per_unit": 0.1})");
    for (const char* s : {"p.json", "e.json"}) {
        const CmdResult r = run("voxelize " + dir.path(s) + " -o " + dir.path("v.vdb") + " --resolution 16", dir);
        EXPECT_EQ(r.code, 0) << s << ": " << r.err;
    }
    // Beyond it, the value is printed with the digits that tell it from the limit.
    expectRefused("voxelize @hot.obj -o @out.vdb --resolution 16", 1,
                  "@hot.obj: material 'hot': emission 1.00010005e+30 is not a radiance in [0, 1e+30] W/(sr m^2)",
                  {{"hot.obj", "mtllib hot.mtl\nusemtl hot\nv 0 0 0\nv 1e-3 0 0\nv 0 1e-3 0\nf 1 2 3\n"},
                   {"hot.mtl", "newmtl hot\nKd 0.5 0.5 0.5\nKe 1.0001e30 1 1\n"}});
}

// A 1e27 W light in a sub-micron scene baked Inf irradiance with exit 0: the cluster sums are
// exact (fixed point relative to the mean irradiance), their conversion to the cache's float
// overflowed. The mean irradiance is bounded (1e32 W/m^2); below it the bake is finite.
TEST(Limits, MeanIrradianceBeyondFloatIsRefused) {
    const std::string mesh = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";  // 0.5 units^2: 5e-13 m^2 at 1e-6 m per unit
    auto scene = [](const char* power) {
        return std::string(R"({"meshes": [{"file": "m.obj"}], "meters_per_unit": 1e-6,
                               "point_lights": [{"position": [0.2, 0.2, 0.5], "power": )") + power + "}]}";
    };
    expectRefused("bake @s.json -o @out.vdb --resolution 16 --photons 1000", 1,
                  "@s.json: the lights' 1e+27 W over the scene's 5e-13 m^2 of surface is a mean irradiance of "
                  "2e+39 W/m^2, more than 1e+32 (irradiance is stored as float; lower the power or enlarge the scene)",
                  {{"m.obj", mesh}, {"s.json", scene("1e27")}});
    // 1e19 W there is a mean of 2e31 W/m^2: baked, and the cache loads (a load refuses Inf).
    test::TempDir dir;
    dir.write("m.obj", mesh);
    dir.write("s.json", scene("1e19"));
    const CmdResult b = run("bake " + dir.path("s.json") + " -o " + dir.path("c.vdb") + " --resolution 16 --photons 1000", dir);
    ASSERT_EQ(b.code, 0) << b.err;
    const CmdResult r = run("render " + dir.path("s.json") + " --cache " + dir.path("c.vdb") + " -o " + dir.path("i.exr") +
                                " --eye 0.3,0.3,2 --target 0.3,0.3,0 --width 8 --height 8 --spp 1 --quiet", dir);
    EXPECT_EQ(r.code, 0) << r.err;
}
}  // namespace
}  // namespace vdb_bake
