# gazed_hal: one header per device class at this level, one folder per backend.
file(GLOB GAZED_HAL_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/replay/*.cpp)
add_library(gazed_hal STATIC ${GAZED_HAL_SOURCES})
target_include_directories(gazed_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed_hal PUBLIC ${OpenCV_LIBS})
target_include_directories(gazed_hal PUBLIC ${OpenCV_INCLUDE_DIRS})
