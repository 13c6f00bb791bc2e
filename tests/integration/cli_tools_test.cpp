// End-to-end tests of the inspection and reporting tools of the vdb_bake executable:
// `inspect --slice` images checked against the grid values of a real bake, --quiet and
// --verbose on every subcommand, and their error messages.
#include <sys/wait.h>

#include <array>
#include <cstdio>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "cli_run.h"
#include "test_util.h"
#include "vdb_bake/inspect/colormap.h"

namespace vdb_bake {
namespace {

using test::CmdResult;
using test::run;

size_t countFiles(const test::TempDir& dir) {
    size_t n = 0;
    for (auto& e : std::filesystem::directory_iterator(dir.path(""))) n += e.is_regular_file();
    return n;
}

// One small lit bake shared by the tests of this file (made once, ~1 s).
const std::string& sharedBake() {
    static test::TempDir dir;  // removed at exit
    static std::string path;
    if (path.empty()) {
        path = dir.path("bake.vdb");
        CmdResult r = run("bake " + test::cornellScenePath() + " -o " + path +
                              " --resolution 40 --photons 40000 --seed 5 --quiet", dir);
        EXPECT_EQ(r.code, 0) << r.err;
    }
    return path;
}

struct Rgba8 {
    int width = 0, height = 0;
    std::vector<uint8_t> px;
    const uint8_t* at(int x, int y) const { return px.data() + (size_t(y) * size_t(width) + size_t(x)) * 4; }
};

Rgba8 readPng(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    EXPECT_TRUE(in) << path;
    Rgba8 img;
    if (!in) return img;
    EXPECT_EQ(in->spec().nchannels, 4);
    img.width = in->spec().width;
    img.height = in->spec().height;
    img.px.resize(size_t(img.width) * size_t(img.height) * 4);
    EXPECT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, img.px.data()));
    return img;
}

openvdb::Vec3SGrid::Ptr readIrradiance(const std::string& path) {
    openvdb::initialize();
    openvdb::io::File f(path);
    f.open();
    auto g = openvdb::gridPtrCast<openvdb::Vec3SGrid>(f.readGrid("irradiance"));
    f.close();
    return g;
}

float luminance(const openvdb::Vec3s& v) { return 0.2126f * v[0] + 0.7152f * v[1] + 0.0722f * v[2]; }

// The slice image of a real bake shows, voxel by voxel, the luminance of the irradiance grid
// as read here with plain OpenVDB: colour from the documented mapping, empty voxels
// transparent, the frame and plane as the JSON summary says.
TEST(CliSlice, ImageMatchesTheGridVoxelByVoxel) {
    test::TempDir dir;
    const std::string bake = sharedBake();
    auto grid = readIrradiance(bake);
    ASSERT_TRUE(grid);
    const openvdb::CoordBBox bb = grid->evalActiveVoxelBoundingBox();
    auto acc = grid->getConstAccessor();
    struct Case {
        std::string plane;
        int axis, u, v, index;
    };
    const int mid = (bb.min().z() + bb.max().z()) / 2;
    const double midWorld = grid->transform().indexToWorld(openvdb::Coord(0, 0, mid)).z();
    const std::vector<Case> cases = {
        {"z=" + std::to_string(midWorld + 0.3 * grid->voxelSize()[0]), 2, 0, 1, mid},  // rounds to mid
        {"x=@3", 0, 2, 1, 3},
        {"y=@1", 1, 0, 2, 1},
    };
    for (const Case& c : cases) {
        CmdResult r = run("inspect " + bake + " --slice " + c.plane + " -o " + dir.path("s.png") +
                              " --pixels-per-voxel 3 --json", dir);
        ASSERT_EQ(r.code, 0) << c.plane << ": " << r.err;
        EXPECT_EQ(test::withoutProgressLines(r.err), "") << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_EQ(j["index"].get<int>(), c.index) << c.plane;
        EXPECT_EQ(j["u_min"].get<int>(), bb.min()[c.u]);
        EXPECT_EQ(j["v_min"].get<int>(), bb.min()[c.v]);
        const int w = j["width_voxels"], h = j["height_voxels"];
        EXPECT_EQ(w, bb.max()[c.u] - bb.min()[c.u] + 1);
        EXPECT_EQ(h, bb.max()[c.v] - bb.min()[c.v] + 1);

        // Expected range and colours from the grid itself.
        float lo = 1e30f, hi = -1e30f;
        size_t active = 0;
        for (int i = 0; i < w; ++i)
            for (int k = 0; k < h; ++k) {
                openvdb::Coord x;
                x[c.axis] = c.index;
                x[c.u] = bb.min()[c.u] + i;
                x[c.v] = bb.min()[c.v] + k;
                openvdb::Vec3s val;
                if (!acc.probeValue(x, val)) continue;
                ++active;
                lo = std::min(lo, luminance(val));
                hi = std::max(hi, luminance(val));
            }
        ASSERT_GT(active, 50u) << c.plane;
        ASSERT_GT(hi, lo) << "slice " << c.plane << " is constant; the test would prove little";
        EXPECT_EQ(j["active_voxels"].get<size_t>(), active);
        EXPECT_FLOAT_EQ(j["range"][0].get<float>(), lo);
        EXPECT_FLOAT_EQ(j["range"][1].get<float>(), hi);

        const Rgba8 img = readPng(dir.path("s.png"));
        ASSERT_EQ(img.width, j["image_size"][0].get<int>());
        ASSERT_GE(img.height, 3 * h);
        size_t checked = 0;
        for (int row = 0; row < h; ++row)
            for (int col = 0; col < w; ++col) {
                openvdb::Coord x;
                x[c.axis] = c.index;
                x[c.u] = bb.min()[c.u] + col;
                x[c.v] = bb.max()[c.v] - row;  // top row = largest v
                openvdb::Vec3s val;
                const bool on = acc.probeValue(x, val);
                const uint8_t* p = img.at(3 * col + 1, 3 * row + 1);
                if (!on) {
                    EXPECT_EQ(p[3], 0) << c.plane << " voxel " << x;
                    continue;
                }
                const auto rgb = colorMapSrgb(ColorMap::Viridis, (luminance(val) - lo) / (hi - lo));
                for (int k = 0; k < 3; ++k)
                    ASSERT_NEAR(p[k], rgb[size_t(k)] * 255.f, 1.01f) << c.plane << " voxel " << x;
                ASSERT_EQ(p[3], 255);
                ++checked;
            }
        EXPECT_EQ(checked, active);
        // The legend panel below the slice is opaque.
        EXPECT_EQ(img.at(0, img.height - 1)[3], 255);
    }
}

// --raw writes the values themselves: exactly the grid's luminance, alpha = active.
TEST(CliSlice, RawExrHoldsTheGridValues) {
    test::TempDir dir;
    const std::string bake = sharedBake();
    auto grid = readIrradiance(bake);
    auto acc = grid->getConstAccessor();
    const openvdb::CoordBBox bb = grid->evalActiveVoxelBoundingBox();
    for (const std::string comp : {"luminance", "rgb"}) {
        CmdResult r = run("inspect " + bake + " --slice x=@2 --raw --component " + comp + " -o " +
                              dir.path("v.exr"), dir);
        ASSERT_EQ(r.code, 0) << r.err;
        EXPECT_NE(r.out.find("raw values, one pixel per voxel"), std::string::npos) << r.out;
        auto in = OIIO::ImageInput::open(dir.path("v.exr"));
        ASSERT_TRUE(in);
        const OIIO::ImageSpec spec = in->spec();
        const int nc = comp == "rgb" ? 4 : 2;
        ASSERT_EQ(spec.nchannels, nc);
        EXPECT_EQ(spec.channel_name(nc - 1), "A");
        EXPECT_EQ(spec.get_string_attribute("vdb_bake:grid"), "irradiance");
        EXPECT_EQ(spec.get_int_attribute("vdb_bake:index"), 2);
        ASSERT_EQ(spec.width, bb.max().z() - bb.min().z() + 1);  // x slice: u = z
        ASSERT_EQ(spec.height, bb.max().y() - bb.min().y() + 1);  // v = y
        std::vector<float> px(size_t(spec.width) * spec.height * nc);
        ASSERT_TRUE(in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, px.data()));
        size_t active = 0;
        for (int row = 0; row < spec.height; ++row)
            for (int col = 0; col < spec.width; ++col) {
                const openvdb::Coord x(2, bb.max().y() - row, bb.min().z() + col);
                openvdb::Vec3s val;
                const bool on = acc.probeValue(x, val);
                const float* p = &px[(size_t(row) * spec.width + col) * nc];
                ASSERT_EQ(p[nc - 1], on ? 1.f : 0.f) << x;
                if (!on) continue;
                ++active;
                if (comp == "rgb")
                    for (int k = 0; k < 3; ++k) EXPECT_EQ(p[k], val[k]) << x;
                else
                    EXPECT_EQ(p[0], luminance(val)) << x;
            }
        EXPECT_GT(active, 100u);
    }
}

// Scalar grids of the cache (weight, cluster_count), log scale, true colour, .exr, --width.
TEST(CliSlice, OtherGridsAndOptions) {
    test::TempDir dir;
    const std::string bake = sharedBake();
    CmdResult r = run("inspect " + bake + " --slice y=@1 --grid cluster_count -o " + dir.path("n.png"), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("grid 'cluster_count' (float)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("values: min 1, max "), std::string::npos) << r.out;
    // The display grids Blender and Houdini read are grids like any other.
    r = run("inspect " + bake + " --slice z=@20 --grid color --component rgb -o " + dir.path("d.png"), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("grid 'color' (vec3s, rgb)"), std::string::npos) << r.out;
    r = run("inspect " + bake + " --slice z=@20 --grid weight --log --colormap inferno --width 300 -o " +
                dir.path("w.exr") + " --json", dir);
    ASSERT_EQ(r.code, 0) << r.err;
    auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["scale"], "log");
    EXPECT_EQ(j["colormap"], "inferno");
    EXPECT_EQ(j["slice_size"][0], 300);
    EXPECT_GT(j["range"][0].get<double>(), 0.0);
    r = run("inspect " + bake + " --slice z=@20 --component rgb --no-legend -o " + dir.path("c.png"), dir);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("true colour"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("image: "), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("legend below"), std::string::npos) << r.out;
}

// Errors: one line naming the flag or file, exit 2 for usage and 1 for bad input, no file.
void expectSliceError(const std::string& args, int code, const std::string& message) {
    test::TempDir dir;
    std::string a = args, m = message;
    for (std::string* s : {&a, &m})
        for (size_t pos; (pos = s->find("@OUT")) != std::string::npos;) s->replace(pos, 4, dir.path("out.png"));
    CmdResult r = run(a, dir);
    EXPECT_EQ(r.code, code) << a << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("vdb_bake: error: " + m), std::string::npos) << "stderr: " << r.err << "\nexpected: " << m;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(countFiles(dir), 0u) << a;
}

TEST(CliSliceErrors, OutOfBoundsMissingGridAndBadFlags) {
    const std::string bake = sharedBake();
    expectSliceError("inspect " + bake + " --slice z=5000 -o @OUT", 2,
                     "--slice z=5000: outside grid 'irradiance' (z from ");
    expectSliceError("inspect " + bake + " --slice y=@-3 -o @OUT", 2,
                     "--slice y=@-3: outside grid 'irradiance' (y from ");
    expectSliceError("inspect " + bake + " --slice w=1 -o @OUT", 2,
                     "--slice: expected x|y|z=VALUE (world units) or x|y|z=@INDEX, got 'w=1'");
    expectSliceError("inspect " + bake + " --slice z=@3 --grid nosuch -o @OUT", 2,
                     "--grid nosuch: " + bake + " has no grid 'nosuch' (it has: ");
    expectSliceError("inspect " + bake + " --slice z=@3 --grid weight --component rgb -o @OUT", 2,
                     "--component rgb: grid 'weight' is a scalar (float) grid");
    expectSliceError("inspect " + bake + " --slice z=@3 --colormap jet -o @OUT", 2,
                     "--colormap: unknown map 'jet' (use viridis, inferno or gray)");
    expectSliceError("inspect " + bake + " --slice z=@3 --raw -o @OUT", 2,
                     "@OUT: --raw writes values as float, use an .exr output");
    expectSliceError("inspect " + bake + " --slice z=@3 -o @OUT.jpg", 2,
                     "@OUT.jpg: slice images are .png or .exr, not '.jpg'");
    expectSliceError("inspect " + bake + " --slice z=@3", 2, "--slice: needs -o FILE (.png or .exr)");
    expectSliceError("inspect " + bake + " --grid weight", 2, "--grid requires --slice");
    expectSliceError("inspect " + bake + " --slice z=@3 --range 5,1 -o @OUT", 2,
                     "--range: expected MIN,MAX with MIN < MAX, got 5,1");
    expectSliceError("inspect " + bake + " --slice z=@3 --pixels-per-voxel 0 -o @OUT", 2,
                     "--pixels-per-voxel: must be in [1, 1024]");
    expectSliceError("inspect " + bake + " --slice z=@3 --pixels-per-voxel 600 -o @OUT", 2,
                     "slice image would be ");
    expectSliceError("inspect /nonexistent/c.vdb --slice z=@3 -o @OUT", 1, "/nonexistent/c.vdb: no such file");
    {
        test::TempDir dir;
        std::ifstream in(bake, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const std::string cut = dir.write("cut.vdb", bytes.substr(0, 5000));
        expectSliceError("inspect " + cut + " --slice z=@3 -o @OUT", 1,
                         cut + ": not a readable VDB file (truncated");
    }
    expectSliceError("inspect " + bake + " --slice z=@3 -o /nonexistent/s.png", 1,
                     "/nonexistent/s.png: directory '/nonexistent' does not exist");
}

TEST(CliSliceErrors, KdTreeBakesAndUnlitCaches) {
    test::TempDir dir;
    ASSERT_EQ(run("bake " + test::cornellScenePath() + " -o " + dir.path("k.vdb") +
                      " --cache-backend kdtree-knn --photons 2000 --quiet", dir).code, 0);
    expectSliceError("inspect " + dir.path("k.vdb") + " --slice z=1 -o @OUT", 1,
                     dir.path("k.vdb") + ": a kdtree-knn photon-map bake stores points, not voxels; "
                                         "--slice needs an octree cache");
    ASSERT_EQ(run("voxelize " + test::cornellScenePath() + " -o " + dir.path("v.vdb") +
                      " --resolution 16 --quiet", dir).code, 0);
    expectSliceError("inspect " + dir.path("v.vdb") + " --slice z=@3 --log -o @OUT", 2,
                     "--log: the slice has no values > 0 (maximum 0); use a linear scale or --range");
    // Linear works on the unlit cache: every active voxel at the bottom of the map.
    CmdResult r = run("inspect " + dir.path("v.vdb") + " --slice z=@3 -o " + dir.path("u.png"), dir);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("values: min 0, max 0 W/m^2"), std::string::npos) << r.out;
}

// --quiet: nothing on stdout or stderr for a successful run of every subcommand.
TEST(CliVerbosity, QuietPrintsNothingOnEverySubcommand) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    const std::vector<std::string> cmds = {
        "voxelize " + scene + " -o " + dir.path("v.vdb") + " --resolution 16 --quiet",
        "bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 16 --photons 5000 --quiet",
        "bake " + scene + " -o " + dir.path("k.vdb") + " --cache-backend kdtree-1nn --photons 2000 --quiet",
        "render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("r.png") +
            " --width 16 --height 16 --spp 1 --gather-rays 4 --quiet",
        "inspect " + dir.path("b.vdb") + " --quiet",
        "inspect " + dir.path("b.vdb") + " --slice z=@8 -o " + dir.path("s.png") + " --quiet",
    };
    for (const auto& c : cmds) {
        CmdResult r = run(c, dir);
        EXPECT_EQ(r.code, 0) << c << "\n" << r.err;
        EXPECT_EQ(r.out, "") << c;
        EXPECT_EQ(r.err, "") << c;
    }
    EXPECT_TRUE(test::fileExists(dir.path("s.png")));
}

// --verbose: settings, threads, memory and a line per stage, on stderr; stdout keeps the summary.
TEST(CliVerbosity, VerbosePrintsSettingsAndStageLines) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    struct Case {
        std::string cmd;
        std::vector<std::string> lines;
    };
    const std::vector<Case> cases = {
        {"voxelize " + scene + " -o " + dir.path("v.vdb") + " --resolution 16 --threads 1",
         {"vdb_bake: threads: 1 (--threads)\n", "vdb_bake: stage load: ", "vdb_bake: scene " + scene + ": 32 triangles",
          "vdb_bake: memory estimate: ", "vdb_bake: stage voxelize: ",
          "vdb_bake: grid: voxel size 37.28 world units (from --resolution), resolution 16",
          "vdb_bake: stage write: ", "vdb_bake: wrote " + dir.path("v.vdb") + ": ", "vdb_bake: stage total: "}},
        {"bake " + scene + " -o " + dir.path("b.vdb") + " --resolution 16 --photons 5000",
         {"vdb_bake: threads: ", "vdb_bake: stage bvh: ", "vdb_bake: stage voxelize: ",
          "vdb_bake: radius: ", "world units, automatic: h = sqrt(50 * A / (pi * N)) = ",
          "N = 5000 photons", "vdb_bake: photons: 5000, max depth 100, seed 1",
          "vdb_bake: stage trace+splat: ", "vdb_bake: stage write: ", "vdb_bake: peak RSS "}},
        {"bake " + scene + " -o " + dir.path("k.vdb") + " --cache-backend kdtree-knn --photons 2000",
         {"vdb_bake: stage trace: ", "vdb_bake: stage kd-tree build: ", "vdb_bake: photon map: kdtree-knn",
          "vdb_bake: stage write: "}},
        {"render " + scene + " --cache " + dir.path("b.vdb") + " -o " + dir.path("r.png") +
             " --width 16 --height 16 --spp 1 --gather-rays 4",
         {"vdb_bake: camera 'main': eye (", "vdb_bake: render: mode gather, 16x16, 1 spp (1 shaded), 4 gather rays",
          "vdb_bake: cache " + dir.path("b.vdb") + ": ", "vdb_bake: stage cache: ",
          "vdb_bake: stage render: ", "vdb_bake: rays: 256 primary", "vdb_bake: stage write: "}},
        {"inspect " + dir.path("b.vdb"), {"vdb_bake: stage read: "}},
        {"inspect " + dir.path("b.vdb") + " --slice z=@8 -o " + dir.path("s.png"),
         {"vdb_bake: stage read: ", "vdb_bake: slice: grid 'irradiance' (vec3s), plane z=@8",
          "vdb_bake: stage write: "}},
    };
    for (const auto& c : cases) {
        CmdResult r = run(c.cmd + " --verbose", dir);
        ASSERT_EQ(r.code, 0) << c.cmd << "\n" << r.err;
        for (const auto& l : c.lines) EXPECT_NE(r.err.find(l), std::string::npos) << c.cmd << "\nmissing: " << l << "\n" << r.err;
        EXPECT_EQ(r.out.find("vdb_bake: stage"), std::string::npos) << "verbose lines belong on stderr";
        EXPECT_NE(r.out, "") << c.cmd << ": the normal summary is still printed";
    }
    // inspect --json --verbose: stdout stays valid JSON.
    CmdResult j = run("inspect " + dir.path("b.vdb") + " --json --verbose", dir);
    ASSERT_EQ(j.code, 0);
    EXPECT_NO_THROW(nlohmann::json::parse(j.out));
    // Both flags at once is a usage error.
    CmdResult both = run("voxelize " + scene + " -o " + dir.path("x.vdb") + " --quiet --verbose", dir);
    EXPECT_EQ(both.code, 2);
    EXPECT_NE(both.err.find("vdb_bake: error: --quiet excludes --verbose"), std::string::npos) << both.err;
    EXPECT_FALSE(test::fileExists(dir.path("x.vdb")));
}

// Issue #15: every stage of a run gets its line, so the stage lines add up to the total (the MIP
// build had none, and its time showed up nowhere).
TEST(CliVerbosity, MipBuildIsAStage) {
    test::TempDir dir;
    const std::string scene = test::cornellScenePath();
    for (const std::string cmd : {"voxelize", "bake"}) {
        const CmdResult r = run(cmd + " " + scene + " -o " + dir.path("m.vdb") +
                                    " --resolution 16 --mip-levels 2 --verbose" +
                                    (cmd == "bake" ? " --photons 2000" : ""),
                                dir);
        ASSERT_EQ(r.code, 0) << r.err;
        const size_t mip = r.err.find("vdb_bake: stage mip: ");
        EXPECT_NE(mip, std::string::npos) << cmd << "\n" << r.err;
        EXPECT_LT(mip, r.err.find("vdb_bake: stage write: ")) << cmd << "\n" << r.err;
    }
}

}  // namespace
}  // namespace vdb_bake
