# ctest `install.find_package`: `cmake --install` the build tree into a scratch prefix, then
# configure, build and run tests/downstream against it (find_package(vdb_bake)).
# Variables (-D): BUILD_DIR, SOURCE_DIR, WORK_DIR, SCENE_FILE, BUILD_TYPE, CXX_COMPILER,
# GENERATOR, LAUNCHER (compiler launcher, may be empty), PYTHON (the interpreter the Python module
# is built for; empty: no Python module).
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
foreach(f libvdb_bake.a vdb_bake/libvdb_bake_image.so vdb_bake-config.cmake vdb_bake-config-version.cmake
          vdb_bake-targets.cmake)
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

# The image module (util/image_codec.h) is loaded on first use from beside the program that needs
# it: each installed client must load the installed module, not the build tree's. The dynamic
# linker's log (LD_DEBUG=files, on stderr) names the file it opened.
file(GLOB_RECURSE installed_module "${prefix}/lib*/vdb_bake/libvdb_bake_image.so")
function(expect_installed_module what)
    execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=files ${ARGN}
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
    endif()
    string(FIND "${err}" "file=${installed_module} " at)
    if(at EQUAL -1)
        string(REGEX MATCHALL "file=[^ ]*libvdb_bake_image[^ ]*" loaded "${err}")
        message(FATAL_ERROR "${what} did not load the installed ${installed_module} (loaded: ${loaded})")
    endif()
    set(STEP_OUTPUT "${out}" PARENT_SCOPE)
endfunction()
file(MAKE_DIRECTORY "${WORK_DIR}/out")
expect_installed_module("installed vdb_bake render -o .png" "${prefix}/bin/vdb_bake" render "${SCENE_FILE}"
    -o "${WORK_DIR}/out/cli.png" --mode path --path-depth 2 --width 8 --height 8 --spp 1 --quiet)
if(PYTHON)
    file(GLOB_RECURSE installed_python "${prefix}/*/vdb_bake.cpython-*.so")
    get_filename_component(python_dir "${installed_python}" DIRECTORY)
    # (The script's lines are separated by newlines: a ';' would split the CMake argument.)
    expect_installed_module("installed Python module render(output=.png)" ${CMAKE_COMMAND} -E env
        "PYTHONPATH=${python_dir}" ${PYTHON} -c
        "import vdb_bake\nassert vdb_bake.__file__.startswith('${prefix}'), vdb_bake.__file__\nvdb_bake.render(vdb_bake.Scene.load('${SCENE_FILE}'), mode='path', path_depth=2, width=8, height=8, spp=1, output='${WORK_DIR}/out/py.png')")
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
expect_installed_module("running downstream" "${build}/downstream" "${SCENE_FILE}" "${WORK_DIR}/out")
message("${STEP_OUTPUT}")
if(NOT STEP_OUTPUT MATCHES "downstream: ok")
    message(FATAL_ERROR "downstream did not report ok")
endif()
