#include "vdb_bake/inspect/slice.h"

#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "vdb_bake/util/openvdb.h"
#include <openvdb/io/File.h>

#include "vdb_bake/cache/cache.h"
#include "vdb_bake/vdbio/vdb_file.h"
#include "vdb_bake/util/decimal.h"
#include "vdb_bake/util/error.h"

namespace vdb_bake {

namespace {

// Largest frame side, voxels: keeps a slice of a pathological grid from allocating gigabytes.
constexpr int kMaxFrameSide = 16384;

std::string fmt(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

bool isPointGrid(const openvdb::GridBase& g) {
    return g.valueType().rfind("ptdataidx", 0) == 0;
}

// The u (horizontal) and v (vertical) axes of a slice normal to @p axis (see slice.h).
void planeAxes(int axis, int& u, int& v) {
    if (axis == 0) {
        u = 2;
        v = 1;
    } else if (axis == 1) {
        u = 0;
        v = 2;
    } else {
        u = 0;
        v = 1;
    }
}

// Rejects transforms whose index axes are not the world axes: an index plane would then not
// be a world-space x/y/z = const plane.
void requireAxisAligned(const std::string& path, const openvdb::GridBase& g) {
    const auto& xf = g.constTransform();
    if (!xf.isLinear())
        throw InputError(path + ": grid '" + g.getName() +
                         "' has a non-linear (frustum) transform; " VDB_OPT(
                             "slice") " needs an axis-aligned one");
    const openvdb::Vec3d o = xf.indexToWorld(openvdb::Vec3d(0.0));
    for (int a = 0; a < 3; ++a) {
        openvdb::Vec3d e(0.0);
        e[a] = 1.0;
        const openvdb::Vec3d d = xf.indexToWorld(e) - o;
        for (int b = 0; b < 3; ++b)
            if (b != a && std::abs(d[b]) > 1e-9 * std::abs(d[a]))
                throw InputError(path + ": grid '" + g.getName() +
                                 "' is rotated or sheared; " VDB_OPT(
                                     "slice") " needs an axis-aligned transform");
        if (!(d[a] > 0.0))
            throw InputError(path + ": grid '" + g.getName() +
                             "' has a flipped or degenerate transform; " VDB_OPT(
                                 "slice") " needs positive voxel sizes");
    }
}

// Active index bbox of @p g from the statistics OpenVDB writes with every grid; false when the
// file has none (grid statistics disabled) or the grid is empty.
bool statsBBox(const openvdb::GridBase& g, openvdb::CoordBBox& bb) {
    auto count = g.getMetadata<openvdb::Int64Metadata>(openvdb::GridBase::META_FILE_VOXEL_COUNT);
    auto lo = g.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MIN);
    auto hi = g.getMetadata<openvdb::Vec3IMetadata>(openvdb::GridBase::META_FILE_BBOX_MAX);
    if (!count || !lo || !hi || count->value() <= 0) return false;
    bb = openvdb::CoordBBox(openvdb::Coord(lo->value()), openvdb::Coord(hi->value()));
    return !bb.empty();
}

std::string unitOf(const std::string& grid, SliceComponent c) {
    std::string base = grid;
    // Strip a cluster-layer suffix "_<k>".
    const size_t us = base.rfind('_');
    if (us != std::string::npos && us + 1 < base.size() &&
        base.find_first_not_of("0123456789", us + 1) == std::string::npos)
        base.resize(us);
    if (base == "irradiance" || base == "irradiance_back") return "W/m^2";
    if (base == "area") return "units^2";
    if (base == "cluster_count") return c == SliceComponent::Auto ? "clusters" : "";
    return "";
}

// Reads the frame's voxels of a typed grid into @p s.
template <typename GridT>
void sampleTyped(const openvdb::GridBase& base, Slice& s) {
    const GridT& grid = static_cast<const GridT&>(base);
    auto acc = grid.getConstAccessor();
    using ValueT = typename GridT::ValueType;
    constexpr bool kVector = openvdb::VecTraits<ValueT>::IsVec;
    const size_t n = size_t(s.width) * size_t(s.height);
    s.values.assign(n * size_t(s.channels), 0.f);
    s.state.assign(n, Slice::kEmpty);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo, minPos = lo;
    for (int j = 0; j < s.height; ++j)
        for (int i = 0; i < s.width; ++i) {
            openvdb::Coord c;
            c[s.axis] = s.index;
            c[s.uAxis] = s.uOf(i);
            c[s.vAxis] = s.vOf(j);
            ValueT value;
            if (!acc.probeValue(c, value)) continue;
            float out[3] = {0.f, 0.f, 0.f};
            if constexpr (kVector) {
                const float x = float(value[0]), y = float(value[1]), z = float(value[2]);
                switch (s.component) {
                    case SliceComponent::X:
                        out[0] = x;
                        break;
                    case SliceComponent::Y:
                        out[0] = y;
                        break;
                    case SliceComponent::Z:
                        out[0] = z;
                        break;
                    case SliceComponent::Length:
                        out[0] = std::sqrt(x * x + y * y + z * z);
                        break;
                    case SliceComponent::Rgb:
                        out[0] = x;
                        out[1] = y;
                        out[2] = z;
                        break;
                    default:
                        out[0] = 0.2126f * x + 0.7152f * y + 0.0722f * z;
                        break;
                }
            } else if constexpr (std::is_same_v<ValueT, bool>) {
                out[0] = value ? 1.f : 0.f;
            } else {
                out[0] = float(value);
            }
            const size_t p = s.at(i, j);
            bool finite = true;
            for (int k = 0; k < s.channels; ++k) {
                s.values[p * size_t(s.channels) + size_t(k)] = out[k];
                finite = finite && std::isfinite(out[k]);
            }
            if (!finite) {
                s.state[p] = Slice::kInvalid;
                ++s.invalidCount;
                continue;
            }
            s.state[p] = Slice::kActive;
            ++s.activeCount;
            for (int k = 0; k < s.channels; ++k) {
                lo = std::min(lo, double(out[k]));
                hi = std::max(hi, double(out[k]));
                if (out[k] > 0.f) minPos = std::min(minPos, double(out[k]));
            }
        }
    if (s.activeCount) {
        s.minValue = lo;
        s.maxValue = hi;
        s.minPositive = std::isfinite(minPos) ? minPos : 0.0;
    }
}

}  // namespace

const char* axisName(int axis) {
    return axis == 0 ? "x" : axis == 1 ? "y" : "z";
}

const char* sliceComponentName(SliceComponent c) {
    return enumName(kSliceComponentNames, c);
}

SlicePlane parseSlicePlane(const std::string& text) {
    SlicePlane p;
    p.text = text;
    const std::string usage =
        VDB_OPT("slice") ": expected x|y|z=VALUE (world units) or x|y|z=@INDEX, got '" + text + "'";
    if (text.size() < 3 || text[1] != '=') throw UsageError(usage);
    const char a = char(std::tolower(static_cast<unsigned char>(text[0])));
    if (a < 'x' || a > 'z') throw UsageError(usage);
    p.axis = a - 'x';
    std::string value = text.substr(2);
    if (value[0] == '@') {
        p.byIndex = true;
        const std::optional<long long> v = parseDecimalInteger(value.substr(1));
        if (!v || *v < INT32_MIN || *v > INT32_MAX)
            throw UsageError(VDB_OPT("slice") " " + text +
                             ": '@' must be followed by an integer voxel index");
        p.index = int(*v);
    } else {
        const std::optional<double> v = parseDecimal(value);
        if (!v) {
            char* end = nullptr;
            const double d = std::strtod(value.c_str(), &end);
            if (*end == '\0' && end != value.c_str() && !std::isfinite(d))
                throw UsageError(VDB_OPT("slice") " " + text + ": position must be finite");
            throw UsageError(usage);
        }
        p.world = *v;
    }
    return p;
}

SliceComponent parseSliceComponent(const std::string& name) {
    return parseEnum(kSliceComponentNames, name, "component", "component");
}

Slice sampleSlice(const std::string& path, const SliceRequest& request) {
    CheckedVdbFile file(path);
    const std::vector<VdbGridEntry>& entries = file.entries();
    const openvdb::MetaMap::Ptr meta = file.metadataPtr();
    const openvdb::GridPtrVecPtr headers = file.gridMetadata();

    openvdb::GridBase::Ptr header;
    std::string names;
    for (const auto& g : *headers) {
        names += (names.empty() ? "" : ", ") + g->getName();
        if (g->getName() == request.grid) header = g;
    }
    if (auto backend = (*meta)["cache_backend"]; backend && backend->str().rfind("kdtree", 0) == 0)
        throw InputError(path + ": a " + backend->str() +
                         " photon-map bake stores points, not voxels; " VDB_OPT(
                             "slice") " needs an octree cache");
    if (!header)
        throw UsageError(VDB_OPT("grid") " " + request.grid + ": " + path + " has no grid '" +
                         request.grid + "' (it has: " + (names.empty() ? "none" : names) + ")");
    if (isPointGrid(*header))
        throw InputError(path + ": grid '" + request.grid +
                         "' holds points, not voxels; " VDB_OPT("slice") " needs a voxel grid");
    if (const VdbGridEntry* e = findVdbGrid(entries, request.grid);
        !e || (e->tree != VdbTreeCheck::Walked && e->tree != VdbTreeCheck::Instance))
        throw InputError(path + ": grid '" + request.grid + "' has a tree of type " +
                         (e ? e->type : "?") + ", which " VDB_OPT("slice") " cannot read");

    Slice s;
    s.file = path;
    s.grid = request.grid;
    s.valueType = header->valueType();
    const bool vector = s.valueType == "vec3s" || s.valueType == "vec3d";
    const bool scalar = s.valueType == "float" || s.valueType == "double" ||
                        s.valueType == "int32" || s.valueType == "int64" || s.valueType == "bool";
    if (!vector && !scalar)
        throw InputError(
            path + ": grid '" + request.grid + "' has type " + s.valueType +
            ", which " VDB_OPT(
                "slice") " cannot show (float, double, int32, int64, bool, vec3s, vec3d)");
    s.integerValued = s.valueType == "int32" || s.valueType == "int64" || s.valueType == "bool";
    s.component = request.component;
    if (scalar && s.component != SliceComponent::Auto)
        throw UsageError(std::string(VDB_OPT("component") " ") + sliceComponentName(s.component) +
                         ": grid '" + request.grid + "' is a scalar (" + s.valueType + ") grid");
    if (vector && s.component == SliceComponent::Auto) s.component = SliceComponent::Luminance;
    s.channels = s.component == SliceComponent::Rgb ? 3 : 1;
    requireAxisAligned(path, *header);

    // The frame: active bbox over the grids sharing this grid's transform.
    const openvdb::math::Transform& xf = header->constTransform();
    openvdb::CoordBBox frame;
    bool haveOwn = statsBBox(*header, frame);
    for (const auto& g : *headers) {
        openvdb::CoordBBox bb;
        if (g != header && !isPointGrid(*g) && g->constTransform() == xf && statsBBox(*g, bb)) {
            if (haveOwn) frame.expand(bb);
        }
    }
    // The whole grid is read, not only the plane: OpenVDB's clipped read seeks over leaves with
    // the per-leaf sizes in the grid's delayed-load metadata, which the VDB check does not
    // compare with the leaves themselves.
    const openvdb::GridBase::Ptr grid = file.grid(request.grid);
    if (!haveOwn) {
        // No statistics in the file (or an empty grid): the grid's own extent.
        frame = grid->evalActiveVoxelBoundingBox();
        if (grid->activeVoxelCount() == 0 || frame.empty())
            throw InputError(path + ": grid '" + request.grid + "' has no active voxels");
    }

    s.axis = request.plane.axis;
    planeAxes(s.axis, s.uAxis, s.vAxis);
    const openvdb::Vec3d vs = xf.voxelSize();
    for (int a = 0; a < 3; ++a) s.voxelSize[a] = vs[a];
    if (request.plane.byIndex) {
        s.index = request.plane.index;
    } else {
        openvdb::Vec3d w(0.0);
        w[s.axis] = request.plane.world;
        const double idx = xf.worldToIndex(w)[s.axis];
        s.index =
            std::abs(idx) < 2e9 ? int(std::floor(idx + 0.5)) : (idx < 0 ? INT32_MIN : INT32_MAX);
    }
    const int lo = frame.min()[s.axis], hi = frame.max()[s.axis];
    if (s.index < lo || s.index > hi) {
        openvdb::Vec3d a(0.0), b(0.0);
        a[s.axis] = lo - 0.5;
        b[s.axis] = hi + 0.5;
        const std::string ax = axisName(s.axis);
        throw UsageError(VDB_OPT("slice") " " + request.plane.text + ": outside grid '" +
                         request.grid + "' (" + ax + " from " + fmt(xf.indexToWorld(a)[s.axis]) +
                         " to " + fmt(xf.indexToWorld(b)[s.axis]) + " world units, voxels " + ax +
                         "=@" + std::to_string(lo) + " to " + ax + "=@" + std::to_string(hi) + ")");
    }
    {
        openvdb::Vec3d c(0.0);
        c[s.axis] = s.index;
        s.world = xf.indexToWorld(c)[s.axis];
    }
    s.uMin = frame.min()[s.uAxis];
    s.vMin = frame.min()[s.vAxis];
    const int64_t w = int64_t(frame.max()[s.uAxis]) - s.uMin + 1;
    const int64_t h = int64_t(frame.max()[s.vAxis]) - s.vMin + 1;
    if (w > kMaxFrameSide || h > kMaxFrameSide)
        throw InputError(path + ": grid '" + request.grid + "' is " + std::to_string(w) + "x" +
                         std::to_string(h) +
                         " voxels across the slice; " VDB_OPT("slice") " handles at most " +
                         std::to_string(kMaxFrameSide) + " per side");
    s.width = int(w);
    s.height = int(h);

    if (s.valueType == "float")
        sampleTyped<openvdb::FloatGrid>(*grid, s);
    else if (s.valueType == "double")
        sampleTyped<openvdb::DoubleGrid>(*grid, s);
    else if (s.valueType == "int32")
        sampleTyped<openvdb::Int32Grid>(*grid, s);
    else if (s.valueType == "int64")
        sampleTyped<openvdb::Int64Grid>(*grid, s);
    else if (s.valueType == "bool")
        sampleTyped<openvdb::BoolGrid>(*grid, s);
    else if (s.valueType == "vec3s")
        sampleTyped<openvdb::Vec3SGrid>(*grid, s);
    else
        sampleTyped<openvdb::Vec3DGrid>(*grid, s);

    s.quantity = s.grid;
    if (vector) s.quantity += std::string(" ") + sliceComponentName(s.component);
    s.unit = unitOf(s.grid, request.component);
    return s;
}

}  // namespace vdb_bake
