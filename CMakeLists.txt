cmake_minimum_required(VERSION 3.20)
# The version has one source, src/vdb_bake/version.h (kVersion, written into every file's
# metadata): the CMake package's version and the wheel's (pyproject.toml) are read from it.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/src/vdb_bake/version.h _version_line
     REGEX "kVersion = \"[0-9]+\\.[0-9]+\\.[0-9]+\"")
if(NOT _version_line MATCHES "\"([0-9]+\\.[0-9]+\\.[0-9]+)\"")
    message(FATAL_ERROR "src/vdb_bake/version.h: no kVersion = \"MAJOR.MINOR.PATCH\" line")
endif()
project(vdb_bake VERSION ${CMAKE_MATCH_1} LANGUAGES CXX)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS src/vdb_bake/version.h)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(VDB_BAKE_BUILD_TESTS "Build the gtest suite" ON)
option(VDB_BAKE_BUILD_BENCH "Build the Google Benchmark programs" ON)
set(VDB_BAKE_SANITIZE "" CACHE STRING
    "Sanitizers for vdb_bake's own code: address,undefined | thread | empty (none)")
option(VDB_BAKE_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
option(VDB_BAKE_BUILD_PYTHON "Build the Python module (python/, pybind11)" ON)
# The library as a unity build (8 files a unit): OpenVDB's headers are parsed and its templates
# instantiated once per unit instead of once per file, which is most of a cold build's time (the
# CI's budget, docs/RELIABILITY.md "CI"). OFF rebuilds only the file you touched.
option(VDB_BAKE_UNITY "Build the library as a unity build (8 files a unit)" ON)
# An instrumented module cannot be loaded into an uninstrumented interpreter.
if(VDB_BAKE_SANITIZE OR VDB_BAKE_FUZZ)
    set(VDB_BAKE_BUILD_PYTHON OFF)
endif()

# Sanitizers instrument vdb_bake's code (library, CLI, tests); the Debian libraries are not
# instrumented. scripts/sanitize.sh builds and runs them.
if(VDB_BAKE_SANITIZE)
    if(NOT VDB_BAKE_SANITIZE MATCHES "^(address,undefined|undefined,address|address|undefined|thread)$")
        message(FATAL_ERROR "VDB_BAKE_SANITIZE: use address,undefined or thread, got '${VDB_BAKE_SANITIZE}'")
    endif()
    add_compile_options(-fsanitize=${VDB_BAKE_SANITIZE} -fno-omit-frame-pointer)
    if(VDB_BAKE_SANITIZE MATCHES "undefined")
        add_compile_options(-fno-sanitize-recover=undefined)  # a UBSan finding fails the test
    endif()
    add_link_options(-fsanitize=${VDB_BAKE_SANITIZE})
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND SKBUILD)
    # `pip install .` (scikit-build-core, pyproject.toml): the base directory scripts/build.sh
    # gives ccache, so the wheel's build reuses the objects of build/ (same flags, a build
    # directory as deep) instead of compiling the library again.
    set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
        CCACHE_NOHASHDIR=true ${CCACHE_PROGRAM})
elseif(CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# libFuzzer targets (scripts/fuzz.sh): everything is instrumented for coverage and built with
# ASan+UBSan, so a parser bug shows up as a crash with a stack trace.
if(VDB_BAKE_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "VDB_BAKE_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++), got ${CMAKE_CXX_COMPILER_ID}")
    endif()
    # The ignore list by a path relative to the build directory (where Ninja runs the compiler):
    # an absolute path differs per clone and made every fresh clone miss ccache for the whole
    # fuzz build. scripts/fuzz.sh hashes the list's contents into ccache (CCACHE_EXTRAFILES).
    file(RELATIVE_PATH _ubsan_ignore ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}/tests/sanitize/ubsan_ignore.txt)
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
        -fno-sanitize-recover=undefined -fsanitize-ignorelist=${_ubsan_ignore})
    add_link_options(-fsanitize=address,undefined)
endif()

# OpenVDB ships its FindOpenVDB module here on Debian (it is not a config package).
list(APPEND CMAKE_MODULE_PATH "/usr/lib/x86_64-linux-gnu/cmake/OpenVDB")
include(GNUInstallDirs)

find_package(OpenVDB REQUIRED)
find_package(TBB REQUIRED)
find_package(CGAL REQUIRED)
find_package(assimp REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenImageIO REQUIRED)
# Debian's OpenImageIO target lists /usr/include/opencv4, which does not exist without OpenCV.
get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
list(FILTER _oiio_inc EXCLUDE REGEX "opencv4")
set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)
find_package(Threads REQUIRED)

# Warnings live on one interface target so third-party code is not affected.
add_library(vdb_bake_warnings INTERFACE)
target_compile_options(vdb_bake_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
    -Wno-unused-parameter)

# Where `cmake --install` puts the Python module, relative to the prefix (Debian's directory for
# site packages of every python3 minor version). Here, not in python/: the library finds the
# image module relative to it (src/CMakeLists.txt).
set(VDB_BAKE_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "Where cmake --install puts the Python module, relative to the prefix")
# Where it puts the image module (src/CMakeLists.txt, util/image_codec.h), relative to the prefix.
# The wheel (pyproject.toml) sets both: the module at the root of site-packages, the image module
# in vdb_bake.libs/ beside it.
set(VDB_BAKE_IMAGE_MODULE_DIR ${CMAKE_INSTALL_LIBDIR}/vdb_bake CACHE STRING
    "Where cmake --install puts the image module libvdb_bake_image.so, relative to the prefix")
add_subdirectory(src)
add_subdirectory(tools/vdb_bake)
if(VDB_BAKE_BUILD_PYTHON)
    add_subdirectory(python)
endif()

# Installed CMake package: find_package(vdb_bake) -> vdb_bake::vdb_bake (README "Using the
# library"). The config finds the dependencies again, OpenVDB through the module directory
# recorded here.
include(CMakePackageConfigHelpers)
find_path(VDB_BAKE_OPENVDB_MODULE_DIR FindOpenVDB.cmake PATHS ${CMAKE_MODULE_PATH} NO_DEFAULT_PATH)
set(VDB_BAKE_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/vdb_bake)
install(EXPORT vdb_bake-targets NAMESPACE vdb_bake:: DESTINATION ${VDB_BAKE_CMAKE_DIR})
configure_package_config_file(cmake/vdb_bake-config.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/vdb_bake-config.cmake
    INSTALL_DESTINATION ${VDB_BAKE_CMAKE_DIR}
    PATH_VARS CMAKE_INSTALL_INCLUDEDIR CMAKE_INSTALL_BINDIR VDB_BAKE_IMAGE_MODULE_DIR)
# 0.x: a minor release may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vdb_bake-config-version.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vdb_bake-config.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vdb_bake-config-version.cmake
        DESTINATION ${VDB_BAKE_CMAKE_DIR})

if(VDB_BAKE_FUZZ)
    add_subdirectory(tests/fuzz)
endif()

if(VDB_BAKE_BUILD_TESTS)
    enable_testing()
    find_package(GTest REQUIRED)
    add_subdirectory(tests)
endif()

if(VDB_BAKE_BUILD_BENCH)
    find_package(benchmark REQUIRED)
    add_subdirectory(bench)
endif()
