if(NOT GAZED_BUILD_BENCH)
  return()
endif()
# gazed-bench: per-stage time per frame on real frames, dlib's predictor on the
# same frames in the same process, and allocations per frame.
add_executable(gazed-bench ${CMAKE_CURRENT_LIST_DIR}/gazed_bench.cpp)
target_link_libraries(gazed-bench PRIVATE gazed_runtime)
target_compile_options(gazed-bench PRIVATE -O3)
install(TARGETS gazed-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
