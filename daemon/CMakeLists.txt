# gazed_runtime: everything of the daemon but main(), so tests and tools use
# the same config parser, model loading and result writers.
file(GLOB GAZED_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM GAZED_RUNTIME_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(gazed_runtime STATIC ${GAZED_RUNTIME_SOURCES})
target_include_directories(gazed_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed_runtime PUBLIC gazed_algo gazed_hal PkgConfig::TOMLPP ${OpenCV_LIBS})
target_compile_definitions(gazed_runtime PUBLIC
  GAZED_DLIB_LANDMARK_MODEL="${GAZED_DLIB_LANDMARK_MODEL}"
  GAZED_VERSION="${PROJECT_VERSION}"
  GAZED_BUNDLED_REPLAY="${GAZED_BUNDLED_REPLAY}")
if(GAZED_WITH_SYSTEMD)
  target_link_libraries(gazed_runtime PUBLIC PkgConfig::SYSTEMD)
  target_compile_definitions(gazed_runtime PUBLIC GAZED_WITH_SYSTEMD=1)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  add_executable(gazed main.cpp)
  target_link_libraries(gazed PRIVATE gazed_runtime)
  install(TARGETS gazed RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
