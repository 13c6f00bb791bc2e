# The CLI's flag helpers and signal handling are a small library of their own so the tests can
# link them.
add_library(vdb_bake_cli STATIC console_observer.cpp flags.cpp signals.cpp)
target_include_directories(vdb_bake_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vdb_bake_cli PUBLIC vdb_bake_lib CLI11::CLI11 PRIVATE vdb_bake_warnings Threads::Threads)
add_executable(vdb_bake main.cpp)
target_link_libraries(vdb_bake PRIVATE vdb_bake_cli vdb_bake_lib vdb_bake_warnings CLI11::CLI11)
install(TARGETS vdb_bake RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
