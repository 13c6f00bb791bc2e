# Google Benchmark programs. Never run in CI; see docs/BENCHMARKS.md for commands and results.
foreach(b bench_voxelize bench_query bench_photons bench_gather)
    add_executable(${b} ${b}.cpp)
    target_link_libraries(${b} PRIVATE vdb_bake_lib benchmark::benchmark)
    target_compile_definitions(${b} PRIVATE VDB_BAKE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
