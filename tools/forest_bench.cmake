# gazed-forest-bench: random-forest training time, inference speed, and an
# accuracy/speed curve over the number of trees, on synthetic data.
add_executable(gazed-forest-bench ${PROJECT_SOURCE_DIR}/tools/forest_bench.cpp)
target_link_libraries(gazed-forest-bench PRIVATE gazed_runtime)
