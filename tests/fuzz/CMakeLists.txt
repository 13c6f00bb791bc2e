# libFuzzer targets, one per parser. Built only with -DVDB_BAKE_FUZZ=ON and clang; run them
# with scripts/fuzz.sh. Seed inputs: tests/fuzz/corpus/<target>/.
foreach(target scene_json mesh_import cache_load)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    target_include_directories(fuzz_${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(fuzz_${target} PRIVATE vdb_bake_lib)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
