# gazed_algo: pure computation. No I/O, no OS calls, no dependency on hal/.
# Every .cpp in this folder belongs to it.
file(GLOB GAZED_ALGO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gazed_algo STATIC ${GAZED_ALGO_SOURCES})
target_include_directories(gazed_algo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed_algo PUBLIC Eigen3::Eigen)
if(GAZED_WITH_DLIB)
  target_link_libraries(gazed_algo PUBLIC dlib::dlib)
  target_compile_definitions(gazed_algo PUBLIC GAZED_WITH_DLIB=1)
endif()
target_compile_options(gazed_algo PRIVATE -O3)
