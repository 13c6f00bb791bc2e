// Axis-aligned slices through one voxel grid of a .vdb file (`vdb_bake inspect --slice`).
//
// Pipeline position: after the cache; reads files with plain OpenVDB calls, so it slices any
// grid of a vdb_bake octree cache (irradiance, weight, cluster_count, normal, the `_k` layers)
// and the scalar and vector grids of other tools' files too. Point grids (kd-tree photon-map
// bakes) have no voxels to slice and are refused. inspect/slice_image.h turns a Slice into a
// false-colour image.
//
// Plane orientation (index space): the slice is the plane of voxels with index coordinate
// `index` along `axis`. Its horizontal image axis u and vertical axis v are
//   z slice: u = x, v = y      x slice: u = z, v = y      y slice: u = x, v = z
// (the vertical axis is y whenever y lies in the plane: scenes here are y-up). u grows to the
// right and v upwards, so image row 0 is the largest v. The extent is the active bounding box
// of the file's grids that share this grid's transform, so every slice of a cache has the same
// frame whichever grid or position is chosen.
#pragma once

#include <cstdint>
#include <string>
#include <vector>
#include "vdb_bake/util/enum_names.h"

namespace vdb_bake {

/// A slice position from the command line: "z=0.5" (world units) or "z=@40" (index space).
struct SlicePlane {
    int axis = 2;          ///< 0 = x, 1 = y, 2 = z
    bool byIndex = false;  ///< true for the "@INDEX" form
    double world = 0.0;    ///< world-space coordinate along axis (when !byIndex)
    int index = 0;         ///< index-space voxel coordinate along axis (when byIndex)
    std::string text;      ///< as given, for messages
};

/// Parses "x|y|z=VALUE" or "x|y|z=@INDEX". Throws UsageError naming --slice.
SlicePlane parseSlicePlane(const std::string& text);

/// What a voxel's value becomes in the image.
enum class SliceComponent {
    Auto,       ///< the value of a scalar grid; luminance of a vector grid
    Luminance,  ///< Rec. 709 luminance 0.2126 r + 0.7152 g + 0.0722 b of a vector grid
    X,
    Y,
    Z,       ///< one component of a vector grid
    Length,  ///< vector length
    Rgb,     ///< the vector itself, shown as true colour
};
inline constexpr EnumName<SliceComponent> kSliceComponentNames[] = {
    {SliceComponent::Auto, "auto"},     {SliceComponent::Luminance, "luminance"},
    {SliceComponent::X, "x"},           {SliceComponent::X, "r"},
    {SliceComponent::Y, "y"},           {SliceComponent::Y, "g"},
    {SliceComponent::Z, "z"},           {SliceComponent::Z, "b"},
    {SliceComponent::Length, "length"}, {SliceComponent::Rgb, "rgb"}};

/// "auto" | "luminance" | "x" | "y" | "z" | "r" | "g" | "b" | "length" | "rgb". Throws
/// UsageError naming --component.
SliceComponent parseSliceComponent(const std::string& name);

struct SliceRequest {
    std::string grid = "irradiance";
    SlicePlane plane;
    SliceComponent component = SliceComponent::Auto;
};

/// The sampled values of a slice, one per voxel of the frame, top row (largest v) first.
struct Slice {
    std::string file, grid;
    std::string valueType;  ///< OpenVDB type name: float, double, int32, int64, bool, vec3s, vec3d
    std::string quantity;   ///< what is shown, e.g. "irradiance luminance"
    std::string unit;       ///< of the shown values, e.g. "W/m^2"; empty when unknown
    SliceComponent component = SliceComponent::Auto;  ///< resolved (never Auto)
    bool integerValued = false;                       ///< int/bool grids

    int axis = 2, uAxis = 0, vAxis = 1;
    int index = 0;                    ///< index-space coordinate of the plane along axis
    double world = 0.0;               ///< world-space coordinate of those voxel centres along axis
    double voxelSize[3] = {1, 1, 1};  ///< world units per voxel along x, y, z
    int uMin = 0, vMin = 0;  ///< index-space coordinates of the frame's first column / bottom row
    int width = 0, height = 0;  ///< voxels along u and v
    int channels = 1;           ///< 3 for SliceComponent::Rgb, else 1

    std::vector<float> values;   ///< width * height * channels, row-major, top row first
    std::vector<uint8_t> state;  ///< per voxel: kEmpty, kActive or kInvalid (NaN/Inf value)
    static constexpr uint8_t kEmpty = 0, kActive = 1, kInvalid = 2;

    size_t activeCount = 0;                 ///< active voxels with finite values
    size_t invalidCount = 0;                ///< active voxels whose value is NaN or infinite
    double minValue = 0.0, maxValue = 0.0;  ///< over finite active values (all channels for rgb)
    double minPositive = 0.0;               ///< smallest value > 0 (0 when there is none)

    /// Index of the voxel at column @p i, row @p j (top row 0) into values / state.
    size_t at(int i, int j) const { return size_t(j) * size_t(width) + size_t(i); }
    /// Index-space coordinate along u / v of column @p i / row @p j.
    int uOf(int i) const { return uMin + i; }
    int vOf(int j) const { return vMin + height - 1 - j; }
};

/// Reads the slice @p request describes from @p path. Throws InputError (missing or unreadable
/// file, point grid, grid without voxels, transform that is not axis-aligned) or UsageError
/// (no such grid, a component that does not fit the grid type, plane outside the grid).
Slice sampleSlice(const std::string& path, const SliceRequest& request);

const char* axisName(int axis);
const char* sliceComponentName(SliceComponent c);

}  // namespace vdb_bake
