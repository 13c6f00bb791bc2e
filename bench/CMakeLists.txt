# Google Benchmark programs. Never run in CI; see docs/BENCHMARKS.md for commands and results.
add_executable(bench_voxelize bench_voxelize.cpp)
target_link_libraries(bench_voxelize PRIVATE vdb_bake_lib benchmark::benchmark)
