// vdb_bake version string, written into every VDB file's metadata.
#pragma once

namespace vdb_bake {
inline constexpr const char* kVersion = "0.1.0";
}
