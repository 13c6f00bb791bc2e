// The paths the tests need, from the configure step (tests/CMakeLists.txt): the only test file
// compiled with them, so the others hit ccache in any clone.
#include "test_util.h"

namespace vdb_bake::test {

const std::string& sourceDir() {
    static const std::string dir = VDB_BAKE_SOURCE_DIR;
    return dir;
}

const std::string& vdbBakeExe() {
    static const std::string exe = VDB_BAKE_EXE;
    return exe;
}

}  // namespace vdb_bake::test
