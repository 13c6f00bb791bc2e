// Morton (Z-order) keys: the bits of a 21-bit coordinate spread to every third bit, so three
// interleaved coordinates sort voxels along a space-filling curve (the photon pass sorts its hits
// by them, photons/photon_tracer.cpp; the voxel prediction counts distinct cells with them,
// voxelize/voxel_prediction.cpp).
#pragma once

#include <cstdint>

namespace vdb_bake {

/// Bit b of the low 21 bits of @p v moved to bit 3b (the usual shift-and-mask steps; the other
/// bits of @p v are dropped).
inline uint64_t spreadBits3(uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffull;
    v = (v | v << 16) & 0x1f0000ff0000ffull;
    v = (v | v << 8) & 0x100f00f00f00f00full;
    v = (v | v << 4) & 0x10c30c30c30c30c3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
}

}  // namespace vdb_bake
