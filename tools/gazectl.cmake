# gazectl: talks to a running gazed over its control socket (docs/CONTROL.md).
# Installed next to gazed. Human-readable output needs a JSON parser:
# nlohmann-json3-dev (header-only).
find_package(nlohmann_json 3 REQUIRED)
add_executable(gazectl ${CMAKE_CURRENT_LIST_DIR}/gazectl.cpp)
target_link_libraries(gazectl PRIVATE nlohmann_json::nlohmann_json)
install(TARGETS gazectl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
