# A downstream project built against an installed vdb_bake (tests/downstream/run.cmake installs
# it into a scratch prefix and builds this with CMAKE_PREFIX_PATH pointing there).
cmake_minimum_required(VERSION 3.20)
project(vdb_bake_downstream LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# The version file refuses an incompatible request without loading the package.
find_package(vdb_bake 99 QUIET)
if(vdb_bake_FOUND)
    message(FATAL_ERROR "find_package(vdb_bake 99) accepted version ${vdb_bake_VERSION}")
endif()

find_package(vdb_bake 0.1 REQUIRED)
message(STATUS "vdb_bake ${vdb_bake_VERSION}: ${vdb_bake_DIR}, tool ${vdb_bake_EXECUTABLE}")
if(NOT EXISTS "${vdb_bake_EXECUTABLE}")
    message(FATAL_ERROR "vdb_bake_EXECUTABLE ${vdb_bake_EXECUTABLE} does not exist")
endif()

add_executable(downstream main.cpp)
target_link_libraries(downstream PRIVATE vdb_bake::vdb_bake)
