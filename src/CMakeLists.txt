# The vdb_bake static library: the whole pipeline. CGAL is confined to tri_box.cpp.
add_library(vdb_bake_lib STATIC
    vdb_bake/util/atomic_file.cpp
    vdb_bake/util/interrupt.cpp
    vdb_bake/util/memory_budget.cpp
    vdb_bake/util/progress.cpp
    vdb_bake/scene/scene.cpp
    vdb_bake/scene/import.cpp
    vdb_bake/scene/scene_json.cpp
    vdb_bake/voxelize/tri_box.cpp
    vdb_bake/voxelize/voxelize.cpp
    vdb_bake/cache/cache.cpp
    vdb_bake/cache/cache_io.cpp
    vdb_bake/cache/inspect.cpp
    vdb_bake/cache/memory_estimate.cpp
    vdb_bake/cache/splat.cpp
    vdb_bake/cache/query.cpp
    vdb_bake/cache/mip.cpp
    vdb_bake/cache/filtered_query.cpp
    vdb_bake/scene/embree_scene.cpp
    vdb_bake/scene/lights.cpp
    vdb_bake/photons/photon_tracer.cpp
    vdb_bake/baseline/photon_map.cpp
    vdb_bake/baseline/photon_map_io.cpp
    vdb_bake/render/camera.cpp
    vdb_bake/render/image_io.cpp
    vdb_bake/render/render.cpp
)
target_include_directories(vdb_bake_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdb_bake_lib
    PUBLIC OpenVDB::openvdb TBB::tbb embree
    PRIVATE vdb_bake_warnings nanoflann::nanoflann OpenImageIO::OpenImageIO assimp::assimp nlohmann_json::nlohmann_json CGAL::CGAL)
set_target_properties(vdb_bake_lib PROPERTIES OUTPUT_NAME vdb_bake)
