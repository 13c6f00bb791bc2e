# The vdb_bake static library: the whole pipeline, its folders in data-flow order
# (docs/ARCHITECTURE.md). CGAL is confined to tri_box.cpp.
add_library(vdb_bake_lib STATIC
    vdb_bake/util/atomic_file.cpp
    vdb_bake/util/openvdb_instances_a.cpp
    vdb_bake/util/openvdb_instances_b.cpp
    vdb_bake/util/openvdb_instances_c.cpp
    vdb_bake/util/decimal.cpp
    vdb_bake/util/image_codec.cpp
    vdb_bake/util/interrupt.cpp
    vdb_bake/util/malloc_model.cpp
    vdb_bake/util/memory_budget.cpp
    vdb_bake/util/progress.cpp
    vdb_bake/util/run_log.cpp
    vdb_bake/scene/scene.cpp
    vdb_bake/scene/import.cpp
    vdb_bake/scene/ply.cpp
    vdb_bake/scene/scene_json.cpp
    vdb_bake/scene/gltf_lights.cpp
    vdb_bake/scene/embree_scene.cpp
    vdb_bake/scene/lights.cpp
    vdb_bake/scene/texture.cpp
    vdb_bake/scene/scene_arrays.cpp
    vdb_bake/materials/microfacet.cpp
    vdb_bake/materials/bsdf.cpp
    vdb_bake/cache/cache.cpp
    vdb_bake/cache/normal_cluster.cpp
    vdb_bake/cache/display_grids.cpp
    vdb_bake/cache/backend.cpp
    vdb_bake/cache/splat.cpp
    vdb_bake/cache/query.cpp
    vdb_bake/cache/mip.cpp
    vdb_bake/cache/filtered_query.cpp
    vdb_bake/voxelize/pieces.cpp
    vdb_bake/voxelize/tri_box.cpp
    vdb_bake/voxelize/voxelize.cpp
    vdb_bake/voxelize/voxel_prediction.cpp
    vdb_bake/photons/photon_rounds.cpp
    vdb_bake/photons/photon_tracer.cpp
    vdb_bake/photons/splat_visibility.cpp
    vdb_bake/photons/photon_dump.cpp
    vdb_bake/baseline/photon_map.cpp
    vdb_bake/vdbio/point_file.cpp
    vdb_bake/vdbio/cache_io.cpp
    vdb_bake/vdbio/vdb_file_check.cpp
    vdb_bake/vdbio/vdb_file.cpp
    vdb_bake/vdbio/photon_dump_io.cpp
    vdb_bake/vdbio/photon_map_io.cpp
    vdb_bake/vdbio/shard_file.cpp
    vdb_bake/export/mesh_light.cpp
    vdb_bake/export/gltf_export.cpp
    vdb_bake/export/lightmap.cpp
    vdb_bake/export/usd_export.cpp
    vdb_bake/export/nanovdb_export.cpp
    vdb_bake/render/camera.cpp
    vdb_bake/render/image_io.cpp
    vdb_bake/render/render.cpp
    vdb_bake/inspect/file_report.cpp
    vdb_bake/inspect/json_text.cpp
    vdb_bake/inspect/bitmap_font.cpp
    vdb_bake/inspect/colormap.cpp
    vdb_bake/inspect/slice.cpp
    vdb_bake/inspect/slice_image.cpp
    vdb_bake/inspect/slice_report.cpp
    vdb_bake/pipeline/job_support.cpp
    vdb_bake/pipeline/memory_estimate.cpp
    vdb_bake/pipeline/scene_job.cpp
    vdb_bake/pipeline/voxelize_job.cpp
    vdb_bake/pipeline/bake_job.cpp
    vdb_bake/pipeline/load_bake_job.cpp
    vdb_bake/pipeline/render_job.cpp
    vdb_bake/pipeline/inspect_job.cpp
    vdb_bake/pipeline/slice_job.cpp
    vdb_bake/pipeline/merge_job.cpp
    vdb_bake/pipeline/stats_json.cpp
    vdb_bake/pipeline/query_job.cpp
    vdb_bake/pipeline/save_bake_job.cpp
    vdb_bake/pipeline/export_job.cpp
)
# triangleCrossesBoxCertified's error bounds assume no fused multiply-add (tri_box.h). (A file
# with its own COMPILE_OPTIONS is never put into a unity unit: CMake's rule.)
set_source_files_properties(vdb_bake/voxelize/tri_box.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# NanoVDB (Debian's libnanovdb-dev, header-only; export/nanovdb_*). Its converter pulls in
# OpenVDB's point headers, so the file is compiled alone rather than in a unity unit.
find_path(NANOVDB_INCLUDE_DIR nanovdb/NanoVDB.h)
if(NOT NANOVDB_INCLUDE_DIR)
    message(FATAL_ERROR "nanovdb/NanoVDB.h not found (Debian: libnanovdb-dev, which "
                        "scripts/install-deps.sh installs)")
endif()
set_source_files_properties(vdb_bake/export/nanovdb_export.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
if(VDB_BAKE_UNITY)
    set_target_properties(vdb_bake_lib PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
endif()
# The OpenVDB instances (util/openvdb.h) share nothing a unit would save and are the slowest
# files: each is compiled alone, so the two cores build them side by side.
set_source_files_properties(vdb_bake/util/openvdb_instances_a.cpp vdb_bake/util/openvdb_instances_b.cpp
                            vdb_bake/util/openvdb_instances_c.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# OpenImageIO is a module of its own, loaded on the first image read or write (util/image_codec.h:
# linked into every program, Debian's OIIO and the 260 libraries it brings cost each process
# ~0.35 s of CPU to start). The library finds it beside the installed CLI or Python module
# (relative paths, so a moved prefix works), through the run path of a program linking the
# installed library (cmake/vdb_bake-config.cmake.in), or in this build tree.
add_library(vdb_bake_image MODULE vdb_bake/util/image_codec_oiio.cpp)
target_include_directories(vdb_bake_image PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdb_bake_image PRIVATE vdb_bake_warnings OpenImageIO::OpenImageIO)
set_target_properties(vdb_bake_image PROPERTIES OUTPUT_NAME vdb_bake_image PREFIX lib
    CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/vdb_bake)
file(RELATIVE_PATH _from_bin ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${VDB_BAKE_IMAGE_MODULE_DIR})
file(RELATIVE_PATH _from_python ${CMAKE_INSTALL_PREFIX}/${VDB_BAKE_PYTHON_INSTALL_DIR}
     ${CMAKE_INSTALL_PREFIX}/${VDB_BAKE_IMAGE_MODULE_DIR})
# Only this file knows the paths (they differ per clone, and would defeat ccache in a unity unit).
set_source_files_properties(vdb_bake/util/image_codec.cpp PROPERTIES
    SKIP_UNITY_BUILD_INCLUSION ON
    COMPILE_DEFINITIONS "VDB_BAKE_IMAGE_MODULE_BUILD=\"$<TARGET_FILE:vdb_bake_image>\";VDB_BAKE_IMAGE_MODULE_FROM_BIN=\"${_from_bin}\";VDB_BAKE_IMAGE_MODULE_FROM_PYTHON=\"${_from_python}\"")
add_dependencies(vdb_bake_lib vdb_bake_image)
# Component "image": the wheel installs it with the Python module (pyproject.toml).
install(TARGETS vdb_bake_image LIBRARY DESTINATION ${VDB_BAKE_IMAGE_MODULE_DIR} COMPONENT image)

target_include_directories(vdb_bake_lib PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Header-only private dependencies and the warning flags are needed only to build the library,
# so they stay out of the installed package (BUILD_INTERFACE); the others are linked by users
# of the static library and found again by vdb_bake-config.cmake.
target_link_libraries(vdb_bake_lib
    PUBLIC OpenVDB::openvdb TBB::tbb embree ${CMAKE_DL_LIBS}
    PRIVATE $<BUILD_INTERFACE:vdb_bake_warnings> $<BUILD_INTERFACE:nanoflann::nanoflann>
            assimp::assimp
            $<BUILD_INTERFACE:nlohmann_json::nlohmann_json> CGAL::CGAL
            Blosc::blosc)
set_target_properties(vdb_bake_lib PROPERTIES OUTPUT_NAME vdb_bake EXPORT_NAME vdb_bake)
# The Python module (python/) links the static library into a shared object, so its code must
# be position independent. -fno-semantic-interposition keeps GCC inlining and optimising calls
# between the library's own functions as it does without -fPIC (nothing interposes them).
if(VDB_BAKE_BUILD_PYTHON)
    set_target_properties(vdb_bake_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_compile_options(vdb_bake_lib PRIVATE -fno-semantic-interposition)
endif()
# A sanitizer build's library needs the sanitizer runtime wherever it is linked.
if(VDB_BAKE_SANITIZE)
    target_link_options(vdb_bake_lib INTERFACE -fsanitize=${VDB_BAKE_SANITIZE})
endif()

# `cmake --install`: the library, every public header (same tree as src/, under
# include/vdb_bake/), and the exported target vdb_bake::vdb_bake (see the top-level file).
install(TARGETS vdb_bake_lib EXPORT vdb_bake-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY vdb_bake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
