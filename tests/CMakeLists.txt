# gtest suite. Unit tests mirror src/; tests/integration runs the vdb_bake executable and real
# clients of its files (vdb_print, pyopenvdb).
# The whole suite. A TSan build (scripts/sanitize.sh tsan) compiles only the files of the tests it
# runs, the multi-threaded ones (its --gtest_filter), which halves that cold build.
set(_test_sources
    scene/import_test.cpp
    scene/ply_test.cpp
    scene/light_import_test.cpp
    scene/scene_arrays_test.cpp
    materials/bsdf_test.cpp
    voxelize/tri_box_test.cpp
    voxelize/voxelize_test.cpp
    voxelize/voxel_prediction_test.cpp
    voxelize/pieces_test.cpp
    vdbio/cache_io_test.cpp
    vdbio/vdb_file_check_test.cpp
    vdbio/shard_file_test.cpp
    cache/display_grids_test.cpp
    cache/query_test.cpp
    cache/mip_test.cpp
    cache/splat_test.cpp
    export/mesh_light_test.cpp
    export/lightmap_test.cpp
    photons/photon_physics_test.cpp
    photons/photon_dump_test.cpp
    photons/photon_rounds_test.cpp
    photons/light_physics_test.cpp
    photons/area_light_test.cpp
    render/render_test.cpp
    render/material_render_test.cpp
    render/pixel_sampler_test.cpp
    baseline/photon_map_test.cpp
    vdbio/photon_map_io_test.cpp
    util/interrupt_test.cpp
    util/memory_budget_test.cpp
    util/malloc_model_test.cpp
    util/segmented_buffer_test.cpp
    pipeline/memory_estimate_test.cpp
    pipeline/jobs_test.cpp
    pipeline/query_job_test.cpp
    pipeline/merge_job_test.cpp
    integration/cli_test.cpp
    integration/interrupt_test.cpp
    integration/limits_test.cpp
    integration/determinism_test.cpp
    integration/memory_limit_test.cpp
    inspect/bitmap_font_test.cpp
    inspect/colormap_test.cpp
    inspect/slice_test.cpp
    util/progress_test.cpp
    integration/flag_sweep_test.cpp
    integration/target_error_test.cpp
    integration/thin_walls_test.cpp
    integration/shard_test.cpp
    export/nanovdb_test.cpp
    test_paths.cpp
)
set(_tsan_test_sources
    voxelize/voxelize_test.cpp
    pipeline/jobs_test.cpp
    photons/photon_physics_test.cpp
    photons/photon_dump_test.cpp
    photons/photon_rounds_test.cpp
    render/render_test.cpp
    baseline/photon_map_test.cpp
    vdbio/photon_map_io_test.cpp
    integration/cli_test.cpp
    integration/interrupt_test.cpp
    test_paths.cpp
)
if(VDB_BAKE_SANITIZE STREQUAL "thread")
    add_executable(vdb_bake_tests ${_tsan_test_sources})
else()
    add_executable(vdb_bake_tests ${_test_sources})
endif()
target_include_directories(vdb_bake_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Never a unity build (the library is one, VDB_BAKE_UNITY): the test files keep their
# own helpers of one name in anonymous namespaces (readAll, smallBake, ...), which would clash.
set_target_properties(vdb_bake_tests PROPERTIES UNITY_BUILD OFF)
# The paths go into test_paths.cpp alone: as definitions of every test file they would differ per
# clone and defeat ccache on each fresh CI checkout.
set_source_files_properties(test_paths.cpp PROPERTIES COMPILE_DEFINITIONS
    "VDB_BAKE_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";VDB_BAKE_EXE=\"$<TARGET_FILE:vdb_bake>\"")
target_link_libraries(vdb_bake_tests PRIVATE vdb_bake_cli vdb_bake_lib vdb_bake_warnings GTest::gtest_main
    nlohmann_json::nlohmann_json)
# The .nvdb lookup ported to PNanoVDB.h and compiled as C, as a shader writer would port it
# (export/nanovdb_test.cpp compares it with the query too).
enable_language(C)
add_library(vdb_bake_pnanovdb_lookup STATIC export/pnanovdb_lookup.c)
set_target_properties(vdb_bake_pnanovdb_lookup PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF)
target_link_libraries(vdb_bake_pnanovdb_lookup PRIVATE vdb_bake_warnings)
target_link_libraries(vdb_bake_tests PRIVATE vdb_bake_pnanovdb_lookup)
add_dependencies(vdb_bake_tests vdb_bake)
# The tests that read or write images with OpenImageIO itself (an independent reader of what
# vdb_bake writes; OIIO's TextureSystem as the reference of the texture lookups) are a binary of
# their own: the library loads OIIO only when it needs an image (util/image_codec.h), and a test
# process that links OIIO pays its ~0.35 s start-up in each of its tests, as the CLI did.
if(NOT VDB_BAKE_SANITIZE STREQUAL "thread")  # none of them is in the TSan subset
    add_executable(vdb_bake_image_tests scene/texture_test.cpp integration/cli_tools_test.cpp
        integration/data_loss_test.cpp test_paths.cpp)
    target_include_directories(vdb_bake_image_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    set_target_properties(vdb_bake_image_tests PROPERTIES UNITY_BUILD OFF)
    target_link_libraries(vdb_bake_image_tests PRIVATE vdb_bake_cli vdb_bake_lib vdb_bake_warnings
        GTest::gtest_main nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO)
    add_dependencies(vdb_bake_image_tests vdb_bake)
endif()
# The USD writer (export/usd_export.h, issue #32 part 4): its unit tests are a binary of their
# own so that ctest -R usd selects them (names usd.UsdExport.*).
if(NOT VDB_BAKE_SANITIZE STREQUAL "thread")  # none of them is in the TSan subset
    add_executable(vdb_bake_usd_tests export/usd_export_test.cpp test_paths.cpp)
    target_include_directories(vdb_bake_usd_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    set_target_properties(vdb_bake_usd_tests PROPERTIES UNITY_BUILD OFF)
    target_link_libraries(vdb_bake_usd_tests PRIVATE vdb_bake_lib vdb_bake_warnings GTest::gtest_main)
    add_dependencies(vdb_bake_usd_tests vdb_bake)
    add_dependencies(vdb_bake_tests vdb_bake_usd_tests)
endif()
# The probe integration/memory_limit_test.cpp runs the CLI under (that file's VDB_BAKE_RSS_PROBE
# part): a process small enough not to show in the CLI's peak RSS.
add_executable(vdb_bake_rss_probe integration/memory_limit_test.cpp)
target_compile_definitions(vdb_bake_rss_probe PRIVATE VDB_BAKE_RSS_PROBE)
if(NOT VDB_BAKE_SANITIZE STREQUAL "thread")  # no test of the TSan subset runs them
    add_dependencies(vdb_bake_tests vdb_bake_rss_probe)
endif()
# Bit-for-bit grid comparison of two .vdb files for the Slurm farm test (tests/slurm); built with
# the tests so scripts/sanitize.sh's builds have it too.
add_executable(vdb_grid_compare slurm/vdb_grid_compare.cpp)
target_link_libraries(vdb_grid_compare PRIVATE OpenVDB::openvdb vdb_bake_warnings)
if(NOT VDB_BAKE_SANITIZE STREQUAL "thread")
    add_dependencies(vdb_bake_tests vdb_grid_compare)
endif()

include(GoogleTest)
gtest_discover_tests(vdb_bake_tests DISCOVERY_TIMEOUT 60)
if(TARGET vdb_bake_image_tests)
    gtest_discover_tests(vdb_bake_image_tests DISCOVERY_TIMEOUT 60)
endif()
if(TARGET vdb_bake_usd_tests)
    gtest_discover_tests(vdb_bake_usd_tests DISCOVERY_TIMEOUT 60 TEST_PREFIX "usd.")
endif()

# A client test whose tool is missing is registered all the same and reports SKIPPED with the
# reason (exit 77, its SKIP_RETURN_CODE), so it shows in `ctest -N` and in the summary's "did
# not run" list instead of vanishing. (The bpy and Slurm tests decide at run time: their scripts
# exit 77 themselves.) find_program re-searches a NOTFOUND result, so installing the tool and
# configuring again registers the real test.
function(vdb_bake_skipped_tests reason)
    foreach(_name ${ARGN})
        add_test(NAME ${_name} COMMAND sh -c "echo \"SKIPPED: \$0\"; exit 77" "${reason}")
        set_tests_properties(${_name} PROPERTIES SKIP_RETURN_CODE 77)
    endforeach()
endfunction()

# Real clients read a voxelized Cornell box.
set(_cornell_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients.vdb)
add_test(NAME clients.voxelize_cornell
    COMMAND vdb_bake voxelize ${PROJECT_SOURCE_DIR}/data/cornell/cornell.json
            -o ${_cornell_vdb} --resolution 64 --quiet)
set_tests_properties(clients.voxelize_cornell PROPERTIES FIXTURES_SETUP cornell_vdb)

find_program(VDB_PRINT vdb_print)
string(CONCAT _no_vdb_print "vdb_print not found at configure time (Debian: libopenvdb-tools, "
              "which scripts/install-deps.sh installs); install it and configure again")
if(VDB_PRINT)
    add_test(NAME clients.vdb_print COMMAND ${VDB_PRINT} -l -m ${_cornell_vdb})
    set_tests_properties(clients.vdb_print PROPERTIES FIXTURES_REQUIRED cornell_vdb
        PASS_REGULAR_EXPRESSION "vdb_bake_version: ${PROJECT_VERSION}.*Name: normal_1")
else()
    vdb_bake_skipped_tests("${_no_vdb_print}" clients.vdb_print)
endif()

# The same clients on a cache with MIP levels (bake --mip-levels, issue #7 part B).
set(_cornell_mip_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients_mip.vdb)
add_test(NAME clients.bake_cornell_mip
    COMMAND vdb_bake bake ${PROJECT_SOURCE_DIR}/data/cornell/cornell.json
            -o ${_cornell_mip_vdb} --resolution 32 --photons 2e4 --mip-levels 3 --quiet)
set_tests_properties(clients.bake_cornell_mip PROPERTIES FIXTURES_SETUP cornell_mip_vdb)
if(VDB_PRINT)
    add_test(NAME clients.vdb_print_mip COMMAND ${VDB_PRINT} -l -m ${_cornell_mip_vdb})
    set_tests_properties(clients.vdb_print_mip PROPERTIES FIXTURES_REQUIRED cornell_mip_vdb
        PASS_REGULAR_EXPRESSION "mip_levels: 3.*Name: cluster_count_mip3.*Name: irradiance_mip3")
else()
    vdb_bake_skipped_tests("${_no_vdb_print}" clients.vdb_print_mip)
endif()

# Debian's python3-openvdb is built for the system interpreter, not for pyenv or a venv.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
string(CONCAT _no_system_python3 "/usr/bin/python3 not found at configure time (the pyopenvdb "
              "clients need Debian's python3 and python3-openvdb, which scripts/install-deps.sh "
              "installs); install it and configure again")
if(SYSTEM_PYTHON3)
    add_test(NAME clients.pyopenvdb
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_with_pyopenvdb.py
                ${_cornell_vdb})
    set_tests_properties(clients.pyopenvdb PROPERTIES FIXTURES_REQUIRED cornell_vdb)
    add_test(NAME clients.pyopenvdb_mip
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_mips_with_pyopenvdb.py
                ${_cornell_mip_vdb})
    set_tests_properties(clients.pyopenvdb_mip PROPERTIES FIXTURES_REQUIRED cornell_mip_vdb)
else()
    vdb_bake_skipped_tests("${_no_system_python3}" clients.pyopenvdb clients.pyopenvdb_mip)
endif()

# A lit bake (Blender-style display grids, with a photon dump) and a Houdini-style --half bake,
# read by pyopenvdb, vdb_print and Blender.
set(_cornell_json ${PROJECT_SOURCE_DIR}/data/cornell/cornell.json)
set(_cornell_mtl ${PROJECT_SOURCE_DIR}/data/cornell/cornell_box.mtl)
set(_cornell_obj ${PROJECT_SOURCE_DIR}/data/cornell/cornell_box.obj)
set(_bake_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients_bake.vdb)
set(_houdini_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients_houdini.vdb)
set(_dump_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients_photons.vdb)
add_test(NAME clients.bake_cornell
    COMMAND vdb_bake bake ${_cornell_json} -o ${_bake_vdb} --resolution 48 --photons 5e4 --seed 2
            --dump-photons ${_dump_vdb} --dump-limit 20000 --quiet)
set_tests_properties(clients.bake_cornell PROPERTIES FIXTURES_SETUP cornell_bake)
add_test(NAME clients.bake_cornell_houdini
    COMMAND vdb_bake bake ${_cornell_json} -o ${_houdini_vdb} --resolution 48 --photons 5e4 --seed 2
            --grid-style houdini --half --quiet)
set_tests_properties(clients.bake_cornell_houdini PROPERTIES FIXTURES_SETUP cornell_houdini)

if(VDB_PRINT)
    add_test(NAME clients.vdb_print_bake COMMAND ${VDB_PRINT} -l -m ${_bake_vdb})
    set_tests_properties(clients.vdb_print_bake PROPERTIES FIXTURES_REQUIRED cornell_bake
        PASS_REGULAR_EXPRESSION "cache_format: 2.*color_grid: color.*command_line: vdb_bake bake .*emission_grid: emission.*Name: color.*Name: density.*class: fog volume.*Name: emission")
    add_test(NAME clients.vdb_print_photon_dump COMMAND ${VDB_PRINT} -l -m ${_dump_vdb})
    set_tests_properties(clients.vdb_print_photon_dump PROPERTIES FIXTURES_REQUIRED cornell_bake
        PASS_REGULAR_EXPRESSION "dump_stride: [0-9]+.*dump_total_hits: [0-9]+.*Name: photons.*Tree_ptdataidx32")
else()
    vdb_bake_skipped_tests("${_no_vdb_print}" clients.vdb_print_bake clients.vdb_print_photon_dump)
endif()

if(SYSTEM_PYTHON3)
    add_test(NAME clients.pyopenvdb_bake
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_with_pyopenvdb.py
                ${_bake_vdb} --lit ${_cornell_mtl})
    set_tests_properties(clients.pyopenvdb_bake PROPERTIES FIXTURES_REQUIRED cornell_bake)
    add_test(NAME clients.pyopenvdb_houdini_half
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_with_pyopenvdb.py
                ${_houdini_vdb} --lit ${_cornell_mtl} --color-grid Cd --half)
    set_tests_properties(clients.pyopenvdb_houdini_half PROPERTIES FIXTURES_REQUIRED cornell_houdini)
else()
    vdb_bake_skipped_tests("${_no_system_python3}" clients.pyopenvdb_bake clients.pyopenvdb_houdini_half)
endif()

# The NanoVDB export (export/nanovdb_export.h) read by NanoVDB's own tools (Debian's
# libnanovdb-tools): nanovdb_validate checks every grid and its checksum, nanovdb_print lists the
# grid names and types (tests/export/nanovdb_tools.sh). The .nvdb comes from a small program of
# the library (no CLI subcommand needed).
add_executable(vdb_bake_nanovdb_sample export/nanovdb_sample.cpp)
target_link_libraries(vdb_bake_nanovdb_sample PRIVATE vdb_bake_lib vdb_bake_warnings)
if(NOT VDB_BAKE_SANITIZE STREQUAL "thread")
    add_dependencies(vdb_bake_tests vdb_bake_nanovdb_sample)
endif()
find_program(NANOVDB_PRINT nanovdb_print)
find_program(NANOVDB_VALIDATE nanovdb_validate)
if(NANOVDB_PRINT AND NANOVDB_VALIDATE)
    add_test(NAME clients.nanovdb_tools
        COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/export/nanovdb_tools.sh
                $<TARGET_FILE:vdb_bake_nanovdb_sample> ${_cornell_json}
                ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients.nvdb ${NANOVDB_PRINT} ${NANOVDB_VALIDATE})
    set_tests_properties(clients.nanovdb_tools PROPERTIES SKIP_RETURN_CODE 77)
else()
    vdb_bake_skipped_tests("nanovdb_print or nanovdb_validate not found at configure time (Debian: libnanovdb-tools, which scripts/install-deps.sh installs); install it and configure again"
        clients.nanovdb_tools)
endif()

# Every other kind of file vdb_bake writes, read whole by pyopenvdb (issue #19): a merged
# sharded bake with MIP levels, and the point files (photon dump, kd-tree photon maps), which
# Debian's pyopenvdb cannot read (read_points_with_pyopenvdb.py says why; docs/CACHE_FORMAT.md).
set(_pyvdb_dir ${CMAKE_CURRENT_BINARY_DIR}/clients_pyopenvdb)
add_test(NAME clients.bake_merge_and_points
    COMMAND ${CMAKE_COMMAND} -E chdir ${PROJECT_SOURCE_DIR}/data/cornell sh -c
        "set -e; mkdir -p '${_pyvdb_dir}'; \
         for i in 0 1; do '$<TARGET_FILE:vdb_bake>' bake cornell.json --resolution 24 --photons 2e4 \
           --shard-index $i/2 --shard '${_pyvdb_dir}'/s$i.vdbshard --quiet; done; \
         '$<TARGET_FILE:vdb_bake>' merge '${_pyvdb_dir}'/s0.vdbshard '${_pyvdb_dir}'/s1.vdbshard \
           -o '${_pyvdb_dir}'/merged.vdb --mip-levels 2 --grid-style houdini --quiet; \
         '$<TARGET_FILE:vdb_bake>' bake cornell.json -o '${_pyvdb_dir}'/knn.vdb --photons 2e4 \
           --cache-backend kdtree-knn --quiet; \
         '$<TARGET_FILE:vdb_bake>' bake cornell.json -o '${_pyvdb_dir}'/1nn.vdb --photons 2e4 \
           --cache-backend kdtree-1nn --quiet")
set_tests_properties(clients.bake_merge_and_points PROPERTIES FIXTURES_SETUP pyopenvdb_files)
if(SYSTEM_PYTHON3)
    add_test(NAME clients.pyopenvdb_merged
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_with_pyopenvdb.py
                ${_pyvdb_dir}/merged.vdb --lit ${_cornell_mtl} --color-grid Cd)
    add_test(NAME clients.pyopenvdb_merged_mip
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_mips_with_pyopenvdb.py
                ${_pyvdb_dir}/merged.vdb)
    add_test(NAME clients.pyopenvdb_kdtree_knn
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_points_with_pyopenvdb.py
                ${_pyvdb_dir}/knn.vdb cache_backend stored_points vdb_bake_points_fnv1a)
    add_test(NAME clients.pyopenvdb_kdtree_1nn
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_points_with_pyopenvdb.py
                ${_pyvdb_dir}/1nn.vdb cache_backend stored_points precompute_stride)
    set_tests_properties(clients.pyopenvdb_merged clients.pyopenvdb_merged_mip clients.pyopenvdb_kdtree_knn
        clients.pyopenvdb_kdtree_1nn PROPERTIES FIXTURES_REQUIRED pyopenvdb_files)
    add_test(NAME clients.pyopenvdb_photon_dump
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_points_with_pyopenvdb.py
                ${_dump_vdb} dump_points dump_stride dump_power_scale)
    set_tests_properties(clients.pyopenvdb_photon_dump PROPERTIES FIXTURES_REQUIRED cornell_bake)
    # The add-on's own metadata reader (no OpenVDB in Blender's python) against pyopenvdb.
    add_test(NAME clients.addon_vdb_metadata
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/addon_vdb_meta_test.py
                ${_bake_vdb} ${_houdini_vdb} ${_dump_vdb} ${_pyvdb_dir}/merged.vdb)
    set_tests_properties(clients.addon_vdb_metadata PROPERTIES
        FIXTURES_REQUIRED "cornell_bake;cornell_houdini;pyopenvdb_files")
else()
    vdb_bake_skipped_tests("${_no_system_python3}" clients.pyopenvdb_merged clients.pyopenvdb_merged_mip
        clients.pyopenvdb_kdtree_knn clients.pyopenvdb_kdtree_1nn clients.pyopenvdb_photon_dump
        clients.addon_vdb_metadata)
endif()

# Blender as a python module (scripts/install-bpy.sh): imports both files with
# bpy.ops.object.volume_import. Skipped (exit 77) only when bpy could not be installed.
# The add-on's tests run on two Blenders, each its own bpy venv: 4.5 LTS (clients.blender_*, as
# every Blender test) and the newest 5.x (the same tests with _bpy5: `install-bpy.sh 5`,
# VDB_BAKE_BPY_SERIES=5 picks its venv in integration/bpy_venv.sh); 5.1 and later run CPython
# 3.13, for which the Python module is not built, so the add-on bakes with the CLI there.
foreach(_series 4.5 5)
    if(_series STREQUAL "5")
        set(_sfx _bpy5)
    else()
        set(_sfx "")
    endif()
    foreach(_style blender houdini)
        if(_style STREQUAL "blender")
            set(_file ${_bake_vdb})
            set(_color color)
            set(_fixture cornell_bake)
        else()
            set(_file ${_houdini_vdb})
            set(_color Cd)
            set(_fixture cornell_houdini)
        endif()
        add_test(NAME clients.blender_${_style}${_sfx}
            COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_blender_import.sh ${_file} ${_cornell_obj} ${_color})
        set_tests_properties(clients.blender_${_style}${_sfx} PROPERTIES FIXTURES_REQUIRED ${_fixture}
            SKIP_RETURN_CODE 77 TIMEOUT 120 ENVIRONMENT VDB_BAKE_BPY_SERIES=${_series})
    endforeach()

    # The Blender add-on (tools/blender/vdb_bake_addon, issue #19): installed from its zip into
    # bpy, both operators on a room built in the test, a Cycles frame of the import against
    # vdb_bake's direct render (tests/integration/blender_addon_test.py states the tolerances).
    # With the Python module built, the test also bakes through it (the add-on's module path)
    # where Blender's Python is the module's, and otherwise checks the add-on refuses the folder.
    set(_addon_module_dir "")
    if(VDB_BAKE_BUILD_PYTHON)
        set(_addon_module_dir ${PROJECT_BINARY_DIR}/python)
    endif()
    add_test(NAME clients.blender_addon${_sfx}
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_blender_addon.sh
                ${CMAKE_CURRENT_BINARY_DIR}/blender_addon${_sfx} $<TARGET_FILE:vdb_bake> ${_addon_module_dir})
    set_tests_properties(clients.blender_addon${_sfx} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
        ENVIRONMENT VDB_BAKE_BPY_SERIES=${_series})
    # The add-on's scene writer (it reads the open Blender file into a vdb_bake scene file): each
    # light type, the camera's sensor fit, a mirrored object's winding, a texture, and one warning
    # per thing that does not translate, by message; vdb_bake reads what it writes.
    add_test(NAME clients.blender_scene_writer${_sfx}
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_scene_writer.sh
                ${CMAKE_CURRENT_BINARY_DIR}/blender_scene_writer${_sfx} $<TARGET_FILE:vdb_bake>)
    set_tests_properties(clients.blender_scene_writer${_sfx} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
        ENVIRONMENT VDB_BAKE_BPY_SERIES=${_series})
endforeach()

# USD stages (export/usd_export.h, issue #32 part 4) read by real clients: make_usd_stages.sh bakes
# the Cornell box (Blender and Houdini grid styles) and a small textured scene with awkward
# material names and writes their stages with `vdb_bake export` (the scene's own triangles, and
# one refined and lit by the bake);
# usd.usd_core opens and validates them with Pixar's USD (usd-core, scripts/install-usd.sh) and
# checks the mesh, the units and that the volume's fields resolve to grids of the .vdb;
# usd.blender_import imports them with Blender's USD importer (bpy). Both skip (exit 77) only
# where their Python package cannot be installed.
if(TARGET vdb_bake_usd_tests)
    set(_usd_dir ${CMAKE_CURRENT_BINARY_DIR}/usd_stages)
    add_test(NAME usd.stages
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/make_usd_stages.sh $<TARGET_FILE:vdb_bake>
                ${PROJECT_SOURCE_DIR} ${_usd_dir})
    set_tests_properties(usd.stages PROPERTIES FIXTURES_SETUP usd_stages TIMEOUT 300)
    add_test(NAME usd.usd_core COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_usd_core.sh ${_usd_dir})
    add_test(NAME usd.blender_import
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_blender_usd_import.sh ${_usd_dir})
    set_tests_properties(usd.usd_core usd.blender_import PROPERTIES FIXTURES_REQUIRED usd_stages
        SKIP_RETURN_CODE 77 TIMEOUT 300)
    # Blender compares the light it imports with the values usd-core read (lit/light_values.json).
    set_tests_properties(usd.usd_core PROPERTIES FIXTURES_SETUP usd_light_values)
    set_tests_properties(usd.blender_import PROPERTIES FIXTURES_REQUIRED "usd_stages;usd_light_values")
endif()

# The glTF of `vdb_bake export` (export/gltf_export.h, issue #32 part 2): make_gltf_export.sh
# builds a room in Blender (textured floor, sun, point, spot, camera), bakes it, exports the lit
# .glb and renders vdb_bake's direct view (and the same for the lightmap export, below);
# export.gltf_validator runs the Khronos validator on it (no error, no warning);
# export.gltf_cycles imports it with Blender's glTF importer and renders
# Cycles with no lights and no bounces: each region of a 4 x 4 grid within 5 % of the direct view
# (tests/export/gltf_cycles.py). Skipped (exit 77) only where bpy or the validator cannot be
# installed.
add_test(NAME export.gltf_files
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/make_gltf_export.sh $<TARGET_FILE:vdb_bake>
            ${CMAKE_CURRENT_BINARY_DIR}/gltf_export)
set_tests_properties(export.gltf_files PROPERTIES FIXTURES_SETUP gltf_export SKIP_RETURN_CODE 77
    TIMEOUT 300)
add_test(NAME export.gltf_validator
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_gltf_validate.sh ${CMAKE_CURRENT_BINARY_DIR}/gltf_export)
add_test(NAME export.gltf_cycles
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_gltf_cycles.sh ${CMAKE_CURRENT_BINARY_DIR}/gltf_export)
set_tests_properties(export.gltf_validator export.gltf_cycles PROPERTIES
    FIXTURES_REQUIRED gltf_export SKIP_RETURN_CODE 77 TIMEOUT 300)
# The lightmap export of the same fixture (gltf_export/lm: the room with a second UV map on some
# objects, a box and an emissive panel): the validator on its lit.glb, and Blender's importer
# and Cycles on lit.glb (the lightmapped objects through their second UV map and PNG, the rest
# on COLOR_0) and on colors.glb (--no-lightmap), each region within 5 % of the direct view.
add_test(NAME export.gltf_lightmap_validator
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_gltf_validate.sh ${CMAKE_CURRENT_BINARY_DIR}/gltf_export/lm)
add_test(NAME export.gltf_lightmap_cycles
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_gltf_lightmap_cycles.sh ${CMAKE_CURRENT_BINARY_DIR}/gltf_export)
set_tests_properties(export.gltf_lightmap_validator export.gltf_lightmap_cycles PROPERTIES
    FIXTURES_REQUIRED gltf_export SKIP_RETURN_CODE 77 TIMEOUT 300)
# A lightmap on the second UV set (texCoord 1) under an unlit material, on Blender's glTF
# importer alone, both Blenders: a hand-written one-quad .glb whose texture must be read through
# the second UV map, decoded as sRGB and rendered by Cycles as its texel values
# (tests/export/gltf_lightmap_convention.py; the export puts its lightmaps on TEXCOORD_0).
foreach(_series 4.5 5)
    if(_series STREQUAL "5")
        set(_sfx _bpy5)
    else()
        set(_sfx "")
    endif()
    add_test(NAME export.gltf_lightmap_convention${_sfx}
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/run_gltf_lightmap_convention.sh
                ${CMAKE_CURRENT_BINARY_DIR}/gltf_lightmap_convention${_sfx})
    set_tests_properties(export.gltf_lightmap_convention${_sfx} PROPERTIES SKIP_RETURN_CODE 77
        TIMEOUT 120 ENVIRONMENT VDB_BAKE_BPY_SERIES=${_series})
endforeach()

# The add-on's "Bake light onto meshes" (issue #32 part 1): the Cornell box built in bpy, baked by
# the add-on, its light written onto the meshes as a colour attribute through the Python module
# (Cache.light_mesh), a Cycles frame of the light materials alone against vdb_bake's direct render
# of the same bake (tests/integration/blender_mesh_light_test.py states the tolerance), and the
# operator's refusals by message. Needs the Python module (it is the only way the add-on lights
# meshes).
if(VDB_BAKE_BUILD_PYTHON)
    add_test(NAME clients.blender_mesh_light
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_blender_mesh_light.sh
                ${CMAKE_CURRENT_BINARY_DIR}/blender_mesh_light $<TARGET_FILE:vdb_bake> ${PROJECT_BINARY_DIR}/python)
    set_tests_properties(clients.blender_mesh_light PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
else()
    vdb_bake_skipped_tests("the Python module is not built (VDB_BAKE_BUILD_PYTHON=OFF)" clients.blender_mesh_light)
endif()

# The round trip of issue #19: a room with a point light, a spot, a sun through a window, a
# textured floor and a camera built in Blender (bpy), exported with Blender's glTF exporter,
# rendered by Cycles and by vdb_bake from the .glb's own camera and lights; mean luminance within
# 5 % and each region of a 4 x 4 grid within 10 % (tests/integration/gltf_roundtrip.py).
add_test(NAME clients.gltf_roundtrip
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_gltf_roundtrip.sh
            $<TARGET_FILE:vdb_bake> ${CMAKE_CURRENT_BINARY_DIR}/gltf_roundtrip)
set_tests_properties(clients.gltf_roundtrip PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Issue #29's "Done when" (physically based materials), the suite-sized run of bench/cycles_interior:
# its interior (Principled walls, glossy floor, rough gold sphere, emissive panel, point light,
# soft-edged spot, camera) built in Blender by build_room.py, exported with Blender's glTF
# exporter, baked and rendered by vdb_bake at its defaults and compared with Cycles (128 x 96,
# 512 spp): mean luminance within 3 % and each region of a 4 x 4 grid within 10 %; Cycles' own
# noise at that sample count is about 0.25 % per region (tests/integration/cycles_interior_test.py).
add_test(NAME clients.cycles_interior
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_cycles_interior.sh
            $<TARGET_FILE:vdb_bake> ${CMAKE_CURRENT_BINARY_DIR}/cycles_interior)
set_tests_properties(clients.cycles_interior PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# Blender's area lights against Cycles: a closed room lit only by a rectangle, a disk and an
# ellipse area light (one scaled unequally, one uniformly) and a glossy metal box, built in bpy
# by cycles_area_lights.py and written as a JSON scene; vdb_bake at its defaults and its path
# tracer against Cycles (128 x 96, 512 spp): mean within 3 %, each 4 x 4 region within 10 %.
add_test(NAME clients.cycles_area_lights
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_cycles_area_lights.sh
            $<TARGET_FILE:vdb_bake> ${CMAKE_CURRENT_BINARY_DIR}/cycles_area_lights)
set_tests_properties(clients.cycles_area_lights PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# Issue #30's interior: the materials issue's room with a window, a rectangular area light, a sun
# of 4 degrees through the window, a sky colour and light radii, written by the add-on's scene
# writer from Blender itself; vdb_bake at its defaults and its path tracer against Cycles
# (128 x 96, 1024 spp): mean within 3 %, each 4 x 4 region within 10 %, no writer warning.
add_test(NAME clients.cycles_blender_interior
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_cycles_blender_interior.sh
            $<TARGET_FILE:vdb_bake> ${CMAKE_CURRENT_BINARY_DIR}/cycles_blender_interior)
set_tests_properties(clients.cycles_blender_interior PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# A Blender spot of blend 0.3 on a plane: Cycles (1024 spp, direct light) against vdb_bake's path
# tracer on Blender's glTF export of it, ring by ring about the spot's centre, within 2 % of the
# peak (tests/integration/cycles_spot_edge.py).
add_test(NAME clients.cycles_spot_edge
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_cycles_spot_edge.sh
            ${CMAKE_CURRENT_BINARY_DIR}/cycles_spot_edge $<TARGET_FILE:vdb_bake>)
set_tests_properties(clients.cycles_spot_edge PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# Slurm (issue #18): each test starts its own single-node cluster (scripts/slurm/local-cluster.sh:
# munged, slurmctld, slurmd on 127.0.0.1, stopped by PID) and is skipped (exit 77) with the
# harness's reason where Slurm cannot start. slurm.cluster_harness checks the harness and the job
# mechanics of scripts/farm/slurm with a stand-in for vdb_bake.
add_test(NAME slurm.cluster_harness
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/cluster_harness_test.sh ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/slurm_cluster_harness)
# slurm.farm_bake is the farm bake of issue #18 with the real vdb_bake: 4 shards + merge
# bit-identical to one process, a requeued shard byte-identical, a failed shard cancelling the
# merge, merge refusing a gap and an overlap (tests/slurm/farm_bake_test.sh).
add_test(NAME slurm.farm_bake
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/farm_bake_test.sh ${PROJECT_SOURCE_DIR}
            ${CMAKE_CURRENT_BINARY_DIR}/slurm_farm_bake $<TARGET_FILE:vdb_bake>
            $<TARGET_FILE:vdb_grid_compare>)
# One cluster at a time (RESOURCE_LOCK): the shards compete for the same cores otherwise.
set_tests_properties(slurm.cluster_harness slurm.farm_bake PROPERTIES LABELS slurm
    SKIP_RETURN_CODE 77 TIMEOUT 300 RESOURCE_LOCK slurm_cluster)

# Heavy tests (label "heavy": not in CI; scripts/test.sh runs them with VDB_BAKE_HEAVY=1).
#  docs.images: scripts/docs-images.sh end to end into a scratch directory (bake, renders,
#    Blender; ~2 min on 2 shared cores).
#  clients.blender_voxel_offset: where Cycles draws a voxel, the assumption behind the
#    half-voxel shift in scripts/blender_render.py (a few seconds, but needs Blender).
add_test(NAME docs.images
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/docs-images.sh ${CMAKE_CURRENT_BINARY_DIR}/docs-images)
set_tests_properties(docs.images PROPERTIES LABELS heavy TIMEOUT 900
    ENVIRONMENT "VDB_BAKE_BIN=$<TARGET_FILE:vdb_bake>;VDB_BAKE_DOCS_WORK=${CMAKE_CURRENT_BINARY_DIR}/docs-images/work")
add_test(NAME clients.blender_voxel_offset
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/run_blender_voxel_offset.sh
            ${CMAKE_CURRENT_BINARY_DIR}/blender_voxel_offset)
set_tests_properties(clients.blender_voxel_offset PROPERTIES LABELS heavy TIMEOUT 120)

# `cmake --install` into a scratch prefix and a downstream project using find_package(vdb_bake)
# (tests/downstream). Reuses the compiler launcher (ccache) and a fixed scratch path, so a rerun
# compiles nothing.
add_test(NAME install.find_package
    COMMAND ${CMAKE_COMMAND}
            -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/downstream
            -DSCENE_FILE=${PROJECT_SOURCE_DIR}/data/cornell/cornell.json
            -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
            -DGENERATOR=${CMAKE_GENERATOR} -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
            -DPYTHON=$<$<BOOL:${VDB_BAKE_BUILD_PYTHON}>:${VDB_BAKE_PYTHON_EXECUTABLE}>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/downstream/run.cmake)
set_tests_properties(install.find_package PROPERTIES TIMEOUT 600)

# The folder layout of docs/ARCHITECTURE.md: folders include only the ones before them.
find_program(LAYOUT_PYTHON3 python3 REQUIRED)
add_test(NAME layout.folder_includes
    COMMAND ${LAYOUT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/layout/check_layout.py ${PROJECT_SOURCE_DIR})
# src/ formatted as .clang-format says (skipped, saying so, where clang-format is missing).
add_test(NAME layout.clang_format
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/layout/check_format.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(layout.clang_format PROPERTIES SKIP_RETURN_CODE 77)

# The Python module (python/, issue #20): pytest over tests/python with Debian's interpreter
# (the one the module is built for), the module's directory on PYTHONPATH. The C++ query helper
# answers the same points with single lookups for test_query.py. python.bpy imports the module
# into Blender's python (bpy venv; skipped, exit 77, only where bpy cannot be installed).
if(VDB_BAKE_BUILD_PYTHON)
    add_executable(vdb_bake_query_points python/query_points.cpp)
    target_link_libraries(vdb_bake_query_points PRIVATE vdb_bake_lib vdb_bake_warnings)
    add_dependencies(vdb_bake_tests vdb_bake_query_points vdb_bake_python)
    add_test(NAME python.pytest
        COMMAND ${VDB_BAKE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.pytest PROPERTIES TIMEOUT 600
        ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;PYTHONDONTWRITEBYTECODE=1;VDB_BAKE_SOURCE_DIR=${PROJECT_SOURCE_DIR};VDB_BAKE_EXE=$<TARGET_FILE:vdb_bake>;VDB_BAKE_QUERY_POINTS=$<TARGET_FILE:vdb_bake_query_points>")
    add_test(NAME python.bpy
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/run_bpy_module.sh ${PROJECT_BINARY_DIR}/python)
    set_tests_properties(python.bpy PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
    # `pip install .` (pyproject.toml) into a fresh venv of the module's interpreter, then a bake
    # and a render from that venv, outside the source tree (python/run_wheel.sh). Skipped (exit
    # 77) only where scikit-build-core could not be downloaded (scripts/install-deps.sh says why).
    add_test(NAME python.wheel
        COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/run_wheel.sh ${PROJECT_SOURCE_DIR}
                ${VDB_BAKE_PYTHON_EXECUTABLE})
    set_tests_properties(python.wheel PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1500 PROCESSORS 2)
else()
    string(CONCAT _no_module "the Python module is not built (VDB_BAKE_BUILD_PYTHON=OFF: set by "
                  "sanitizer and fuzz builds, or given at configure time)")
    vdb_bake_skipped_tests("${_no_module}" python.pytest python.bpy python.wheel)
endif()
