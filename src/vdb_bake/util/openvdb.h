// OpenVDB for vdb_bake: <openvdb/openvdb.h> and explicit instantiation declarations of the grid
// types the library and its tests use in many files. Include this header, not an OpenVDB one,
// first (tests/layout/check_layout.py checks that no file includes <openvdb/...> before it).
//
// Why: OpenVDB 10 explicitly instantiates its tools but not Grid, Tree or the tree nodes, so every
// file that makes a FloatGrid compiled the whole tree again: all virtual members (the vtable
// needs them), with their I/O and compression. Declared extern here, they are compiled once, in
// openvdb_instances*.cpp. Measured on tests/inspect/slice_test.cpp (GCC 12, -O2 -g, idle 2-core
// VM): 96.5 s of CPU before, 52.7 s after. The generated code is the same (inline members are
// still instantiated where they are inlined), so outputs do not change.
//
// Not declared, because explicit instantiation of them does not compile in OpenVDB 10:
// LeafNode (LeafNode<T>::str() streams a LeafBuffer, which has no operator<<) and RootNode (a
// const member calls a non-const one of NodeStruct). Their used members stay implicitly
// instantiated where used. Types used in one or two files (double, int64, Vec3d grids, MaskGrid)
// are not declared: compiling all their members once would cost more than it saves.
#pragma once

#include <openvdb/openvdb.h>

/// The tree classes and Grid of a standard 5-4-3 tree over @p LeafT, each preceded by
/// @p KEYWORD (`extern template` here, `template` in openvdb_instances*.cpp).
#define VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, LeafT)                                             \
    KEYWORD class openvdb::tree::InternalNode<LeafT, 4>;                                         \
    KEYWORD class openvdb::tree::InternalNode<openvdb::tree::InternalNode<LeafT, 4>, 5>;         \
    KEYWORD class openvdb::tree::Tree<openvdb::tree::RootNode<                                   \
        openvdb::tree::InternalNode<openvdb::tree::InternalNode<LeafT, 4>, 5>>>;                 \
    KEYWORD class openvdb::Grid<openvdb::tree::Tree<openvdb::tree::RootNode<                     \
        openvdb::tree::InternalNode<openvdb::tree::InternalNode<LeafT, 4>, 5>>>>;

// The leaf types, named so that a macro argument holds no comma.
namespace vdb_bake::openvdb_leaf {
using Float = openvdb::tree::LeafNode<float, 3>;
using Int32 = openvdb::tree::LeafNode<int32_t, 3>;
using Vec3f = openvdb::tree::LeafNode<openvdb::Vec3f, 3>;
using Bool = openvdb::tree::LeafNode<bool, 3>;
using PointData = openvdb::points::PointDataLeafNode<openvdb::PointDataIndex32, 3>;
using PointIndex = openvdb::tools::PointIndexLeafNode<openvdb::PointIndex32, 3>;
}  // namespace vdb_bake::openvdb_leaf

// One line per type, in the .cpp that instantiates it.
#define VDB_BAKE_OPENVDB_FLOAT(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::Float)
#define VDB_BAKE_OPENVDB_INT32(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::Int32)
#define VDB_BAKE_OPENVDB_VEC3F(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::Vec3f)
#define VDB_BAKE_OPENVDB_BOOL(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::Bool)
#define VDB_BAKE_OPENVDB_POINT_DATA(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::PointData)
#define VDB_BAKE_OPENVDB_POINT_INDEX(KEYWORD) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, vdb_bake::openvdb_leaf::PointIndex)

#ifndef VDB_BAKE_OPENVDB_INSTANTIATING
VDB_BAKE_OPENVDB_FLOAT(extern template)
VDB_BAKE_OPENVDB_INT32(extern template)
VDB_BAKE_OPENVDB_VEC3F(extern template)
VDB_BAKE_OPENVDB_BOOL(extern template)
VDB_BAKE_OPENVDB_POINT_DATA(extern template)
VDB_BAKE_OPENVDB_POINT_INDEX(extern template)
#endif
