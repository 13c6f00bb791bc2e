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
#define VDB_BAKE_OPENVDB_GRID_CLASSES(KEYWORD, LeafT)                                    \
    KEYWORD class openvdb::tree::InternalNode<LeafT, 4>;                                 \
    KEYWORD class openvdb::tree::InternalNode<openvdb::tree::InternalNode<LeafT, 4>, 5>; \
    KEYWORD class openvdb::tree::Tree<openvdb::tree::RootNode<                           \
        openvdb::tree::InternalNode<openvdb::tree::InternalNode<LeafT, 4>, 5>>>;         \
    KEYWORD class openvdb::Grid<openvdb::tree::Tree<openvdb::tree::RootNode<             \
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

// The grid types declared here: X(leaf) for each of their leaf types, named in openvdb_leaf.
#define VDB_BAKE_OPENVDB_LEAVES(X) X(Float) X(Int32) X(Vec3f) X(Bool) X(PointData) X(PointIndex)

#ifndef VDB_BAKE_OPENVDB_INSTANTIATING
#define VDB_BAKE_OPENVDB_EXTERN(Leaf) \
    VDB_BAKE_OPENVDB_GRID_CLASSES(extern template, vdb_bake::openvdb_leaf::Leaf)
VDB_BAKE_OPENVDB_LEAVES(VDB_BAKE_OPENVDB_EXTERN)
#undef VDB_BAKE_OPENVDB_EXTERN
#endif
