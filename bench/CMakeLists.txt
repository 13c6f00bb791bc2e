# Google Benchmark programs. Never run in CI; see docs/BENCHMARKS.md for commands and results.
# The source tree path goes into bench_paths.cpp alone (a definition of every file would differ
# per clone and defeat ccache).
add_library(vdb_bake_bench_paths OBJECT bench_paths.cpp)
target_compile_definitions(vdb_bake_bench_paths PRIVATE VDB_BAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
foreach(b bench_voxelize bench_query bench_photons bench_gather bench_query_job bench_cache_io)
    add_executable(${b} ${b}.cpp $<TARGET_OBJECTS:vdb_bake_bench_paths>)
    target_link_libraries(${b} PRIVATE vdb_bake_lib benchmark::benchmark)
endforeach()

# bench/compare: the side-by-side comparison (not a Google Benchmark program). Built with the
# benchmarks; a --quick smoke run is part of the test suite so it keeps working.
add_executable(vdb_bake_compare compare.cpp $<TARGET_OBJECTS:vdb_bake_bench_paths>)
target_link_libraries(vdb_bake_compare PRIVATE vdb_bake_lib vdb_bake_warnings CLI11::CLI11
    nlohmann_json::nlohmann_json)
# bench/gather_study: the equal-time split of primary samples, gather rays and light samples
# (issue #17). Not a Google Benchmark program either; its --quick run is a test.
add_executable(vdb_bake_gather_study gather_study.cpp $<TARGET_OBJECTS:vdb_bake_bench_paths>)
target_link_libraries(vdb_bake_gather_study PRIVATE vdb_bake_lib vdb_bake_warnings CLI11::CLI11
    nlohmann_json::nlohmann_json)

# bench/make_scene.cpp: the procedural scene as OBJ + MTL for CLI runs (bench/scale_bake, issue #21).
add_executable(vdb_bake_make_scene make_scene.cpp)
target_link_libraries(vdb_bake_make_scene PRIVATE vdb_bake_lib vdb_bake_warnings CLI11::CLI11)

# bench/target_error.cpp: --target-error's estimate against the measured error (issue #17).
add_executable(vdb_bake_target_error target_error.cpp $<TARGET_OBJECTS:vdb_bake_bench_paths>)
target_link_libraries(vdb_bake_target_error PRIVATE vdb_bake_lib vdb_bake_warnings CLI11::CLI11)

if(VDB_BAKE_BUILD_TESTS)
    add_test(NAME bench.gather_study_quick
        COMMAND vdb_bake_gather_study --quick --reference-dir ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(bench.gather_study_quick PROPERTIES
        PASS_REGULAR_EXPRESSION "render budget 0.02 s.*path tracing given bake \\+ render")
    add_test(NAME bench.gather_study_bad_split COMMAND vdb_bake_gather_study --evaluate 16x32x8x1)
    set_tests_properties(bench.gather_study_bad_split PROPERTIES PASS_REGULAR_EXPRESSION
        "vdb_bake_gather_study: error: --evaluate: expected SPPxSHADExGATHERxLIGHT with SHADE <= SPP \\(e.g. 64x16x4x1\\), got '16x32x8x1'")
    add_test(NAME bench.make_scene
        COMMAND vdb_bake_make_scene --triangles 2e3 -o ${CMAKE_CURRENT_BINARY_DIR}/make_scene.obj)
    set_tests_properties(bench.make_scene PROPERTIES PASS_REGULAR_EXPRESSION
        "wrote .*make_scene.obj \\(3036 triangles, 2040 vertices\\) and .*make_scene.mtl"
        FIXTURES_SETUP procedural_obj)
    # The written scene is one the CLI reads: its materials (Assimp adds a default one), the emissive one a light.
    add_test(NAME bench.make_scene_bakes
        COMMAND vdb_bake bake ${CMAKE_CURRENT_BINARY_DIR}/make_scene.obj
            -o ${CMAKE_CURRENT_BINARY_DIR}/make_scene.vdb --resolution 32 --photons 1e4 --verbose)
    set_tests_properties(bench.make_scene_bakes PROPERTIES FIXTURES_REQUIRED procedural_obj
        PASS_REGULAR_EXPRESSION "3036 triangles, 4 materials \\(1 emissive\\).*wrote .*make_scene.vdb")
    add_test(NAME bench.make_scene_nan_triangles COMMAND vdb_bake_make_scene --triangles nan -o scene.obj)
    set_tests_properties(bench.make_scene_nan_triangles PROPERTIES PASS_REGULAR_EXPRESSION
        "vdb_bake_make_scene: error: --triangles: nan is not in \\[1e3, 1e8\\]")
    add_test(NAME bench.make_scene_bad_output COMMAND vdb_bake_make_scene -o scene.ply)
    set_tests_properties(bench.make_scene_bad_output PROPERTIES PASS_REGULAR_EXPRESSION
        "vdb_bake_make_scene: error: -o: scene.ply must end in .obj")
    add_test(NAME bench.compare_quick
        COMMAND vdb_bake_compare --quick --json ${CMAKE_CURRENT_BINARY_DIR}/compare_quick.json)
    set_tests_properties(bench.compare_quick PROPERTIES
        PASS_REGULAR_EXPRESSION "final gather.*peak RSS of a bake.*relative RMSE.*targets \\(issue #5\\)")
    # Bad flags: one line naming the flag (the regex replaces the exit-status check).
    add_test(NAME bench.compare_bad_rss_photons COMMAND vdb_bake_compare --rss-photons 1e6,0.5)
    set_tests_properties(bench.compare_bad_rss_photons PROPERTIES PASS_REGULAR_EXPRESSION
        "vdb_bake_compare: error: --rss-photons: photon counts must be whole numbers in \\[1, 1e10\\]")
    add_test(NAME bench.compare_bad_json COMMAND vdb_bake_compare --json /nonexistent_dir/x.json)
    set_tests_properties(bench.compare_bad_json PROPERTIES PASS_REGULAR_EXPRESSION
        "vdb_bake_compare: error: /nonexistent_dir/x.json: directory '/nonexistent_dir' does not exist")
endif()
