// The only benchmark file compiled with the source tree path (bench/CMakeLists.txt).
#include "bench_paths.h"

namespace vdb_bake {
std::string benchCornellScenePath() { return std::string(VDB_BAKE_SOURCE_DIR) + "/data/cornell/cornell.json"; }
}  // namespace vdb_bake
