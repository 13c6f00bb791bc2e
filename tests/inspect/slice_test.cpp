// Slices of grids written here with known values: orientation, frame, values, errors.
#include "vdb_bake/inspect/slice.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>
#include <openvdb/points/PointConversion.h>

#include "test_util.h"
#include "vdb_bake/inspect/slice_image.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {
namespace {

// Value of the test field at index-space voxel (i, j, k): distinct everywhere, so a transposed
// or flipped slice cannot match.
float field(int i, int j, int k) { return float(i + 10 * j + 100 * k) + 0.25f; }

// A float grid "f" (voxel 0.5, voxel (0,0,0) centred at (1, 2, 3)) active on the box
// [0,3]x[0,4]x[0,5] except voxel (1,1,2), which stays empty; (2,3,2) holds NaN. A vec3 grid
// "v" with the same transform and (field, 2 field, -1) on the same voxels, a bool grid "b", an
// int32 grid "n" active on a larger box [-1,3]x[0,6]x[0,5], and "far" with another transform.
std::string writeTestFile(const test::TempDir& dir) {
    openvdb::initialize();
    auto xf = openvdb::math::Transform::createLinearTransform(0.5);
    xf->postTranslate(openvdb::Vec3d(1, 2, 3));
    auto f = openvdb::FloatGrid::create(0.f);
    auto v = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.f));
    auto b = openvdb::BoolGrid::create(false);
    auto n = openvdb::Int32Grid::create(0);
    auto far = openvdb::FloatGrid::create(0.f);
    f->setName("f");
    v->setName("v");
    b->setName("b");
    n->setName("n");
    far->setName("far");
    for (auto* g : {static_cast<openvdb::GridBase*>(f.get()), static_cast<openvdb::GridBase*>(v.get()),
                    static_cast<openvdb::GridBase*>(b.get()), static_cast<openvdb::GridBase*>(n.get())})
        g->setTransform(xf->copy());
    far->setTransform(openvdb::math::Transform::createLinearTransform(2.0));
    for (int i = 0; i <= 3; ++i)
        for (int j = 0; j <= 4; ++j)
            for (int k = 0; k <= 5; ++k) {
                if (i == 1 && j == 1 && k == 2) continue;
                const openvdb::Coord c(i, j, k);
                const float x = (i == 2 && j == 3 && k == 2) ? std::numeric_limits<float>::quiet_NaN()
                                                             : field(i, j, k);
                f->tree().setValueOn(c, x);
                v->tree().setValueOn(c, openvdb::Vec3s(field(i, j, k), 2 * field(i, j, k), -1.f));
                b->tree().setValueOn(c, (i + j + k) % 2 == 0);
            }
    for (int i = -1; i <= 3; ++i)
        for (int j = 0; j <= 6; ++j)
            for (int k = 0; k <= 5; ++k) n->tree().setValueOn(openvdb::Coord(i, j, k), i * j);
    far->tree().setValueOn(openvdb::Coord(500, 0, 0), 1.f);
    const std::string path = dir.path("test.vdb");
    openvdb::io::File file(path);
    file.write({f, v, b, n, far});
    file.close();
    return path;
}

SliceRequest request(const std::string& grid, const std::string& plane,
                     SliceComponent c = SliceComponent::Auto) {
    SliceRequest r;
    r.grid = grid;
    r.plane = parseSlicePlane(plane);
    r.component = c;
    return r;
}

template <typename F>
std::string errorOf(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(SlicePlane, ParsesWorldAndIndexForms) {
    SlicePlane p = parseSlicePlane("z=0.5");
    EXPECT_EQ(p.axis, 2);
    EXPECT_FALSE(p.byIndex);
    EXPECT_DOUBLE_EQ(p.world, 0.5);
    p = parseSlicePlane("x=@40");
    EXPECT_EQ(p.axis, 0);
    EXPECT_TRUE(p.byIndex);
    EXPECT_EQ(p.index, 40);
    p = parseSlicePlane("Y=-3e2");
    EXPECT_EQ(p.axis, 1);
    EXPECT_DOUBLE_EQ(p.world, -300.0);
    EXPECT_EQ(parseSlicePlane("y=@-7").index, -7);
}

TEST(SlicePlane, RejectsMalformedText) {
    const std::string usage = "slice: expected x|y|z=VALUE (world units) or x|y|z=@INDEX, got '";
    for (const char* bad : {"q=1", "z", "z=", "z:1", "z=abc", "z=1cm", "zz=1"})
        EXPECT_EQ(errorOf([&] { parseSlicePlane(bad); }), usage + bad + "'") << bad;
    EXPECT_EQ(errorOf([] { parseSlicePlane("z=@"); }), "slice z=@: '@' must be followed by an integer voxel index");
    EXPECT_EQ(errorOf([] { parseSlicePlane("z=@1.5"); }), "slice z=@1.5: '@' must be followed by an integer voxel index");
    EXPECT_EQ(errorOf([] { parseSlicePlane("z=@99999999999"); }),
              "slice z=@99999999999: '@' must be followed by an integer voxel index");
    EXPECT_EQ(errorOf([] { parseSlicePlane("z=nan"); }), "slice z=nan: position must be finite");
    EXPECT_EQ(errorOf([] { parseSlicePlane("x=inf"); }), "slice x=inf: position must be finite");
}

TEST(SliceComponentNames, ParseAndReject) {
    EXPECT_EQ(parseSliceComponent("r"), SliceComponent::X);
    EXPECT_EQ(parseSliceComponent("b"), SliceComponent::Z);
    EXPECT_EQ(parseSliceComponent("rgb"), SliceComponent::Rgb);
    EXPECT_EQ(errorOf([] { parseSliceComponent("alpha"); }),
              "component: unknown component 'alpha' (use auto, luminance, x|r, y|g, z|b, length or rgb)");
}

// z slice: u = x to the right, v = y upwards (row 0 = largest y).
TEST(Slice, ZSliceValuesOrientationAndFrame) {
    test::TempDir dir;
    const std::string path = writeTestFile(dir);
    // World z = 3 + 0.5 k: 4.0 is k = 2 exactly; 4.2 rounds to k = 2 too.
    for (const char* plane : {"z=4", "z=4.2", "z=@2"}) {
        const Slice s = sampleSlice(path, request("f", plane));
        EXPECT_EQ(s.index, 2) << plane;
        EXPECT_DOUBLE_EQ(s.world, 4.0);
        EXPECT_EQ(s.uAxis, 0);
        EXPECT_EQ(s.vAxis, 1);
        // The frame is the union with "n" (same transform), not "far" (another transform).
        EXPECT_EQ(s.uMin, -1);
        EXPECT_EQ(s.vMin, 0);
        ASSERT_EQ(s.width, 5);
        ASSERT_EQ(s.height, 7);
        EXPECT_EQ(s.channels, 1);
        EXPECT_EQ(s.valueType, "float");
        for (int j = 0; j < s.height; ++j)
            for (int i = 0; i < s.width; ++i) {
                const int x = s.uOf(i), y = s.vOf(j);
                const uint8_t st = s.state[s.at(i, j)];
                const bool inBox = x >= 0 && x <= 3 && y <= 4 && !(x == 1 && y == 1);
                if (!inBox) {
                    EXPECT_EQ(st, Slice::kEmpty) << x << "," << y;
                } else if (x == 2 && y == 3) {
                    EXPECT_EQ(st, Slice::kInvalid);
                } else {
                    EXPECT_EQ(st, Slice::kActive) << x << "," << y;
                    EXPECT_EQ(s.values[s.at(i, j)], field(x, y, 2)) << x << "," << y;
                }
            }
        EXPECT_EQ(s.vOf(0), 6);  // top row is the largest y
        EXPECT_EQ(s.activeCount, 4u * 5u - 2u);
        EXPECT_EQ(s.invalidCount, 1u);
        EXPECT_EQ(s.minValue, double(field(0, 0, 2)));
        EXPECT_EQ(s.maxValue, double(field(3, 4, 2)));
    }
}

// x slice: u = z, v = y. y slice: u = x, v = z.
TEST(Slice, XAndYSliceAxes) {
    test::TempDir dir;
    const std::string path = writeTestFile(dir);
    Slice s = sampleSlice(path, request("f", "x=@3"));
    EXPECT_EQ(s.uAxis, 2);
    EXPECT_EQ(s.vAxis, 1);
    EXPECT_DOUBLE_EQ(s.world, 2.5);
    for (int j = 0; j < s.height; ++j)
        for (int i = 0; i < s.width; ++i) {
            if (s.vOf(j) <= 4) {
                EXPECT_EQ(s.values[s.at(i, j)], field(3, s.vOf(j), s.uOf(i)));
            }
        }
    s = sampleSlice(path, request("f", "y=2.5"));  // y = 2 + 0.5 j: j = 1
    EXPECT_EQ(s.index, 1);
    EXPECT_EQ(s.uAxis, 0);
    EXPECT_EQ(s.vAxis, 2);
    EXPECT_EQ(s.height, 6);
    EXPECT_EQ(s.uOf(2), 1);
    EXPECT_EQ(s.vOf(3), 2);
    EXPECT_EQ(s.state[s.at(2, 3)], Slice::kEmpty);  // voxel (1,1,2)
    EXPECT_EQ(s.values[s.at(4, 0)], field(3, 1, 5));  // column 4 = x 3, row 0 = z 5
}

TEST(Slice, VectorComponentsAndOtherTypes) {
    test::TempDir dir;
    const std::string path = writeTestFile(dir);
    const int i = 3, j = 2;  // x = 2, y = 4 in the z=@1 frame starting at x = -1, top row y = 6
    const float a = field(2, 4, 1);
    Slice s = sampleSlice(path, request("v", "z=@1"));
    EXPECT_EQ(s.component, SliceComponent::Luminance);
    EXPECT_EQ(s.quantity, "v luminance");
    EXPECT_FLOAT_EQ(s.values[s.at(i, j)], 0.2126f * a + 0.7152f * 2 * a - 0.0722f);
    s = sampleSlice(path, request("v", "z=@1", SliceComponent::Y));
    EXPECT_EQ(s.values[s.at(i, j)], 2 * a);
    s = sampleSlice(path, request("v", "z=@1", SliceComponent::Length));
    EXPECT_FLOAT_EQ(s.values[s.at(i, j)], std::sqrt(a * a + 4 * a * a + 1));
    s = sampleSlice(path, request("v", "z=@1", SliceComponent::Rgb));
    ASSERT_EQ(s.channels, 3);
    EXPECT_EQ(s.values[s.at(i, j) * 3 + 0], a);
    EXPECT_EQ(s.values[s.at(i, j) * 3 + 1], 2 * a);
    EXPECT_EQ(s.values[s.at(i, j) * 3 + 2], -1.f);
    EXPECT_EQ(s.minValue, -1.0);
    s = sampleSlice(path, request("b", "z=@1"));
    EXPECT_TRUE(s.integerValued);
    EXPECT_EQ(s.values[s.at(i, j)], (2 + 4 + 1) % 2 == 0 ? 1.f : 0.f);
    EXPECT_EQ(s.state[s.at(i, j)], Slice::kActive);  // a false bool voxel is still active
    s = sampleSlice(path, request("n", "z=@1"));
    EXPECT_EQ(s.values[s.at(0, 0)], -6.f);  // x = -1, y = 6
    EXPECT_EQ(s.activeCount, 35u);
}

TEST(Slice, Errors) {
    test::TempDir dir;
    const std::string path = writeTestFile(dir);
    EXPECT_EQ(errorOf([&] { sampleSlice(path, request("f", "z=9")); }),
              "slice z=9: outside grid 'f' (z from 2.75 to 5.75 world units, voxels z=@0 to z=@5)");
    EXPECT_EQ(errorOf([&] { sampleSlice(path, request("f", "x=@-2")); }),
              "slice x=@-2: outside grid 'f' (x from 0.25 to 2.75 world units, voxels x=@-1 to x=@3)");
    EXPECT_EQ(errorOf([&] { sampleSlice(path, request("g", "z=4")); }),
              "grid g: " + path + " has no grid 'g' (it has: b, f, far, n, v)");
    EXPECT_EQ(errorOf([&] { sampleSlice(path, request("f", "z=4", SliceComponent::Rgb)); }),
              "component rgb: grid 'f' is a scalar (float) grid");
    EXPECT_EQ(errorOf([&] { sampleSlice(dir.path("none.vdb"), request("f", "z=4")); }),
              dir.path("none.vdb") + ": no such file");
    const std::string text = dir.write("text.vdb", "not a vdb");
    EXPECT_NE(errorOf([&] { sampleSlice(text, request("f", "z=4")); }).find(text + ": not a readable VDB file ("),
              std::string::npos);

    // Rotated transform; empty grid; points.
    auto rot = openvdb::FloatGrid::create();
    rot->setName("rot");
    rot->transform().postRotate(0.3, openvdb::math::Y_AXIS);
    rot->tree().setValueOn(openvdb::Coord(0), 1.f);
    auto empty = openvdb::FloatGrid::create();
    empty->setName("empty");
    std::vector<openvdb::Vec3R> pos{openvdb::Vec3R(0.1, 0.2, 0.3)};
    auto xf = openvdb::math::Transform::createLinearTransform(1.0);
    auto points = openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                                       openvdb::points::PointDataGrid>(pos, *xf);
    points->setName("photons");
    const std::string other = dir.path("other.vdb");
    openvdb::io::File f(other);
    f.write({rot, empty, points});
    f.close();
    EXPECT_EQ(errorOf([&] { sampleSlice(other, request("rot", "z=0")); }),
              other + ": grid 'rot' is rotated or sheared; slice needs an axis-aligned transform");
    EXPECT_EQ(errorOf([&] { sampleSlice(other, request("empty", "z=0")); }),
              other + ": grid 'empty' has no active voxels");
    EXPECT_EQ(errorOf([&] { sampleSlice(other, request("photons", "z=0")); }),
              other + ": grid 'photons' holds points, not voxels; slice needs a voxel grid");
}

// The image: pixel blocks show the slice's voxels through the colour map; empty voxels are
// transparent, NaN magenta; the legend labels the range.
TEST(SliceImage, PixelsFollowValuesAndLegendLabelsTheRange) {
    test::TempDir dir;
    const std::string path = writeTestFile(dir);
    const Slice s = sampleSlice(path, request("f", "z=@2"));
    SliceStyle style;
    style.pixelsPerVoxel = 3;
    const SliceScale scale = chooseScale(s, style);
    EXPECT_EQ(scale.lo, s.minValue);
    EXPECT_EQ(scale.hi, s.maxValue);
    const SliceLayout l = layoutSlice(s, style);
    EXPECT_EQ(l.sliceWidth, 15);
    EXPECT_EQ(l.sliceHeight, 21);
    EXPECT_GT(l.imageHeight, l.sliceHeight);
    const Canvas c = renderSliceImage(s, style);
    ASSERT_EQ(c.width, l.imageWidth);
    ASSERT_EQ(c.height, l.imageHeight);
    for (int j = 0; j < s.height; ++j)
        for (int i = 0; i < s.width; ++i) {
            const size_t p = s.at(i, j);
            for (int dy = 0; dy < 3; ++dy)
                for (int dx = 0; dx < 3; ++dx) {
                    const uint8_t* px = c.pixel(3 * i + dx, 3 * j + dy);
                    if (s.state[p] == Slice::kEmpty) {
                        EXPECT_EQ(px[3], 0);
                    } else if (s.state[p] == Slice::kInvalid) {
                        EXPECT_EQ(std::vector<int>(px, px + 4), (std::vector<int>{255, 0, 255, 255}));
                    } else {
                        const float t = float((s.values[p] - s.minValue) / (s.maxValue - s.minValue));
                        const auto rgb = colorMapSrgb(ColorMap::Viridis, t);
                        for (int k = 0; k < 3; ++k)
                            EXPECT_NEAR(px[k], rgb[size_t(k)] * 255.f, 0.51f) << i << "," << j;
                        EXPECT_EQ(px[3], 255);
                    }
                }
        }
    // Lowest and highest value: the ends of the map.
    const auto lo = colorMapSrgb(ColorMap::Viridis, 0.f);
    EXPECT_NEAR(c.pixel(3 * 1, 3 * 6)[0], lo[0] * 255.f, 0.51f);  // x 0, y 0
    // The legend bar's ends are the map's ends, its labels the range.
    EXPECT_NEAR(c.pixel(l.barLeft, l.barTop)[1], lo[1] * 255.f, 0.51f);
    const auto hi = colorMapSrgb(ColorMap::Viridis, 1.f);
    EXPECT_NEAR(c.pixel(l.barRight - 1, l.barTop)[1], hi[1] * 255.f, 0.51f);
    const SliceLegendText text = legendText(s, style, scale);
    EXPECT_EQ(text.labels[0], "200.2");
    EXPECT_EQ(text.labels[2], "243.2");
    EXPECT_EQ(text.caption, "f  z=4 (@2)");
    EXPECT_EQ(text.detail, "linear, viridis; empty: transparent, NaN/Inf: magenta");
    // The max label is drawn right-aligned at the bar's end: the canvas holds its ink there.
    const uint8_t ink[4] = {1, 2, 3, 4};
    const int labelTop = l.barBottom + 4 * l.fontScale;
    const int x0 = l.barRight - textWidth(text.labels[2], l.fontScale);
    Canvas mask(c.width, c.height, std::array<uint8_t, 4>{0, 0, 0, 0}.data());
    drawText(mask, x0, labelTop, text.labels[2], l.fontScale, ink);
    int inkPixels = 0;
    for (int y = 0; y < c.height; ++y)
        for (int x = 0; x < c.width; ++x)
            if (mask.pixel(x, y)[3] == 4) {
                ++inkPixels;
                EXPECT_EQ(c.pixel(x, y)[0], 235) << x << "," << y;
            }
    EXPECT_GT(inkPixels, 20);
}

TEST(SliceImage, ScaleChoices) {
    Slice s;
    s.width = 10;
    s.height = 4;
    s.minValue = 0.0;
    s.maxValue = 100.0;
    s.minPositive = 1e-12;
    SliceStyle style;
    style.log = true;
    SliceScale sc = chooseScale(s, style);
    EXPECT_DOUBLE_EQ(sc.lo, 100.0 * 1e-6);  // six decades down at most
    EXPECT_FLOAT_EQ(sc.normalize(0.1), 0.5f);
    EXPECT_EQ(sc.normalize(0.0), 0.f);
    EXPECT_EQ(sc.normalize(1e9), 1.f);
    s.minPositive = 0.5;
    EXPECT_DOUBLE_EQ(chooseScale(s, style).lo, 0.5);
    style.log = false;
    sc = chooseScale(s, style);
    EXPECT_FLOAT_EQ(sc.normalize(25.0), 0.25f);
    style.haveRange = true;
    style.rangeMin = 10;
    style.rangeMax = 20;
    EXPECT_FLOAT_EQ(chooseScale(s, style).normalize(15.0), 0.5f);
    style.rangeMin = 20;
    EXPECT_EQ(errorOf([&] { chooseScale(s, style); }), "range: expected MIN,MAX with MIN < MAX, got 20,20");
    style.rangeMin = 0;
    style.log = true;
    EXPECT_EQ(errorOf([&] { chooseScale(s, style); }), "range: MIN must be > 0 with log, got 0");
    style.haveRange = false;
    s.maxValue = 0.0;
    EXPECT_EQ(errorOf([&] { chooseScale(s, style); }),
              "log: the slice has no values > 0 (maximum 0); use a linear scale or range");
    // A constant slice maps to the bottom of the map.
    style.log = false;
    EXPECT_EQ(chooseScale(s, style).normalize(0.0), 0.f);
}

TEST(SliceImage, Layout) {
    Slice s;
    s.width = 257;
    s.height = 100;
    SliceStyle style;
    style.legend = false;
    SliceLayout l = layoutSlice(s, style);  // automatic: ceil(512 / 257) = 2 px per voxel
    EXPECT_EQ(l.sliceWidth, 514);
    EXPECT_EQ(l.sliceHeight, 200);
    EXPECT_EQ(l.imageHeight, 200);
    style.width = 1000;
    l = layoutSlice(s, style);
    EXPECT_EQ(l.sliceWidth, 1000);
    EXPECT_EQ(l.sliceHeight, 389);
    style.width = 0;
    style.pixelsPerVoxel = 100;
    EXPECT_EQ(errorOf([&] { layoutSlice(s, style); }),
              "slice image would be 25700x10000 pixels (at most 16384 per side); lower "
              "pixels_per_voxel or width");
}

}  // namespace
}  // namespace vdb_bake
