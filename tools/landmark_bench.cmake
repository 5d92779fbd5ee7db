# gazed-landmark-bench: our landmark inference against dlib's on one image.
add_executable(gazed-landmark-bench ${PROJECT_SOURCE_DIR}/tools/landmark_bench.cpp)
target_link_libraries(gazed-landmark-bench PRIVATE gazed_runtime)
