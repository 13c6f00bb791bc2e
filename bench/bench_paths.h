// The bundled Cornell box for the benchmark programs (path configured into bench_paths.cpp).
#pragma once
#include <string>

namespace vdb_bake {
std::string benchCornellScenePath();
}  // namespace vdb_bake
