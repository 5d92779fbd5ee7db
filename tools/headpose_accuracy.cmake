# gazed-headpose-accuracy: head pose accuracy on synthetic landmark sequences.
add_executable(gazed-headpose-accuracy ${CMAKE_CURRENT_LIST_DIR}/headpose_accuracy.cpp)
target_include_directories(gazed-headpose-accuracy PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed-headpose-accuracy PRIVATE gazed_algo)
