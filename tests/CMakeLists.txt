# gtest suite. Unit tests mirror src/; tests/integration runs the vdb_bake executable and real
# clients of its files (vdb_print, pyopenvdb).
add_executable(vdb_bake_tests
    scene/import_test.cpp
    voxelize/tri_box_test.cpp
    voxelize/voxelize_test.cpp
    cache/cache_io_test.cpp
    cache/query_test.cpp
    cache/mip_test.cpp
    photons/photon_physics_test.cpp
    render/render_test.cpp
    baseline/photon_map_test.cpp
    baseline/photon_map_io_test.cpp
    util/interrupt_test.cpp
    util/memory_budget_test.cpp
    cache/memory_estimate_test.cpp
    integration/cli_test.cpp
    integration/interrupt_test.cpp
    integration/determinism_test.cpp
)
target_include_directories(vdb_bake_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(vdb_bake_tests PRIVATE
    VDB_BAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VDB_BAKE_EXE="$<TARGET_FILE:vdb_bake>")
target_link_libraries(vdb_bake_tests PRIVATE vdb_bake_lib vdb_bake_warnings GTest::gtest_main
    nlohmann_json::nlohmann_json)
add_dependencies(vdb_bake_tests vdb_bake)

include(GoogleTest)
gtest_discover_tests(vdb_bake_tests DISCOVERY_TIMEOUT 60)

# Real clients read a voxelized Cornell box.
set(_cornell_vdb ${CMAKE_CURRENT_BINARY_DIR}/cornell_clients.vdb)
add_test(NAME clients.voxelize_cornell
    COMMAND vdb_bake voxelize ${PROJECT_SOURCE_DIR}/data/cornell/cornell.json
            -o ${_cornell_vdb} --resolution 64 --quiet)
set_tests_properties(clients.voxelize_cornell PROPERTIES FIXTURES_SETUP cornell_vdb)

find_program(VDB_PRINT vdb_print)
if(VDB_PRINT)
    add_test(NAME clients.vdb_print COMMAND ${VDB_PRINT} -l -m ${_cornell_vdb})
    set_tests_properties(clients.vdb_print PROPERTIES FIXTURES_REQUIRED cornell_vdb
        PASS_REGULAR_EXPRESSION "vdb_bake_version: ${PROJECT_VERSION}.*Name: normal_1")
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
endif()

# Debian's python3-openvdb is built for the system interpreter, not for pyenv or a venv.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SYSTEM_PYTHON3)
    add_test(NAME clients.pyopenvdb
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_with_pyopenvdb.py
                ${_cornell_vdb})
    set_tests_properties(clients.pyopenvdb PROPERTIES FIXTURES_REQUIRED cornell_vdb)
    add_test(NAME clients.pyopenvdb_mip
        COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/integration/read_mips_with_pyopenvdb.py
                ${_cornell_mip_vdb})
    set_tests_properties(clients.pyopenvdb_mip PROPERTIES FIXTURES_REQUIRED cornell_mip_vdb)
endif()
