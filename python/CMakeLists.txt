# The Python module `vdb_bake` (pybind11): argument conversion around the pipeline jobs, nothing
# else (docs/ARCHITECTURE.md). Built into ${PROJECT_BINARY_DIR}/python with its type stubs, so
# `PYTHONPATH=BUILD_DIR/python python3 -c "import vdb_bake"` works from the build tree.
#
# Debian's interpreter by default: python3-numpy, python3-pytest and python3-dev are installed
# for /usr/bin/python3 (a pyenv or conda python3 earlier in PATH has none of them). The module
# imports in any CPython of the same minor version (Blender's bpy 4.5 is 3.11, as Debian 12).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
    message(FATAL_ERROR "The Python module needs python3-dev and pybind11-dev (scripts/install-deps.sh); "
                        "configure with -DVDB_BAKE_BUILD_PYTHON=OFF to build without it")
endif()

pybind11_add_module(vdb_bake_python MODULE vdb_bake_module.cpp)
set_target_properties(vdb_bake_python PROPERTIES
    OUTPUT_NAME vdb_bake
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(vdb_bake_python PRIVATE vdb_bake_lib vdb_bake_warnings)
# The stubs beside the module, for editors (PEP 561 lookup next to the extension); copied again
# whenever they change, not only when the module is rebuilt.
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/python/vdb_bake.pyi
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/vdb_bake.pyi
            ${PROJECT_BINARY_DIR}/python/vdb_bake.pyi
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/vdb_bake.pyi)
add_custom_target(vdb_bake_python_stubs ALL DEPENDS ${PROJECT_BINARY_DIR}/python/vdb_bake.pyi)
add_dependencies(vdb_bake_python vdb_bake_python_stubs)
set(VDB_BAKE_PYTHON_EXECUTABLE ${Python_EXECUTABLE} CACHE INTERNAL "interpreter the module is built for")

# `cmake --install`: the module and its stubs into PREFIX/VDB_BAKE_PYTHON_INSTALL_DIR (set in the
# top-level CMakeLists.txt), as component "python" (with "image", what the wheel installs:
# pyproject.toml). The stubs beside the module are what editors (pyright, PyCharm) read; mypy
# reads stubs of an installed module only from a PEP 561 package, so they go in once more as the
# stub-only package vdb_bake-stubs (a single-file module cannot carry py.typed).
install(TARGETS vdb_bake_python LIBRARY DESTINATION ${VDB_BAKE_PYTHON_INSTALL_DIR} COMPONENT python)
install(FILES vdb_bake.pyi DESTINATION ${VDB_BAKE_PYTHON_INSTALL_DIR} COMPONENT python)
install(FILES vdb_bake.pyi DESTINATION ${VDB_BAKE_PYTHON_INSTALL_DIR}/vdb_bake-stubs
        RENAME __init__.pyi COMPONENT python)
