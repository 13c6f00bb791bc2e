add_executable(vdb_bake main.cpp)
target_link_libraries(vdb_bake PRIVATE vdb_bake_lib vdb_bake_warnings CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS vdb_bake RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
