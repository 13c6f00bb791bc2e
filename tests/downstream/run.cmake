# ctest `install.find_package`: `cmake --install` the build tree into a scratch prefix, then
# configure, build and run tests/downstream against it (find_package(vdb_bake)).
# Variables (-D): BUILD_DIR, SOURCE_DIR, WORK_DIR, SCENE_FILE, BUILD_TYPE, CXX_COMPILER,
# GENERATOR, LAUNCHER (compiler launcher, may be empty).
cmake_minimum_required(VERSION 3.20)

function(run_step what)
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
    endif()
    set(STEP_OUTPUT "${out}" PARENT_SCOPE)
endfunction()

set(prefix "${WORK_DIR}/prefix")
set(build "${WORK_DIR}/build")
file(REMOVE_RECURSE "${prefix}" "${build}")

run_step("cmake --install" ${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f bin/vdb_bake include/vdb_bake/cache/cache.h include/vdb_bake/inspect/slice.h
          include/vdb_bake/util/error.h include/vdb_bake/pipeline/bake_job.h)
    if(NOT EXISTS "${prefix}/${f}")
        message(FATAL_ERROR "cmake --install did not install ${f}")
    endif()
endforeach()
# The library directory is lib/ or lib/<multiarch>/ (GNUInstallDirs, depends on the prefix).
foreach(f libvdb_bake.a vdb_bake-config.cmake vdb_bake-config-version.cmake vdb_bake-targets.cmake)
    file(GLOB_RECURSE found "${prefix}/lib*/${f}")
    if(NOT found)
        message(FATAL_ERROR "cmake --install did not install ${f}")
    endif()
endforeach()
file(GLOB_RECURSE stray "${prefix}/*test*" "${prefix}/*bench*" "${prefix}/*.cpp")
if(stray)
    message(FATAL_ERROR "cmake --install installed files that are not part of the package: ${stray}")
endif()

run_step("installed vdb_bake --version" "${prefix}/bin/vdb_bake" --version)
if(NOT STEP_OUTPUT MATCHES "^vdb_bake [0-9]+\\.[0-9]+\\.[0-9]+")
    message(FATAL_ERROR "installed vdb_bake --version printed '${STEP_OUTPUT}'")
endif()

set(launcher "")
if(LAUNCHER)
    set(launcher "-DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER}")
endif()
run_step("configuring tests/downstream" ${CMAKE_COMMAND} -S "${SOURCE_DIR}/tests/downstream"
    -B "${build}" -G "${GENERATOR}" -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
    -DCMAKE_CXX_COMPILER=${CXX_COMPILER} ${launcher} -DCMAKE_PREFIX_PATH=${prefix})
if(NOT STEP_OUTPUT MATCHES "vdb_bake [0-9.]+: ${prefix}/lib[^ ]*/cmake/vdb_bake")
    message(FATAL_ERROR "downstream did not find the installed package:\n${STEP_OUTPUT}")
endif()
run_step("building tests/downstream" ${CMAKE_COMMAND} --build "${build}")
file(MAKE_DIRECTORY "${WORK_DIR}/out")
run_step("running downstream" "${build}/downstream" "${SCENE_FILE}" "${WORK_DIR}/out")
message("${STEP_OUTPUT}")
if(NOT STEP_OUTPUT MATCHES "downstream: ok")
    message(FATAL_ERROR "downstream did not report ok")
endif()
