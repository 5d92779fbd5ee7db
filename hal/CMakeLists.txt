# gazed_hal: one header per device class at this level, one folder per backend.
file(GLOB GAZED_HAL_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/replay/*.cpp)

# The V4L2 backend needs nothing but the kernel's userspace header
# (linux-libc-dev); without it the backend is left out, never a broken build.
option(GAZED_WITH_V4L2 "V4L2 camera backend (hal/v4l2, needs linux/videodev2.h)" ON)
if(GAZED_WITH_V4L2)
  include(CheckIncludeFileCXX)
  check_include_file_cxx(linux/videodev2.h GAZED_HAVE_VIDEODEV2_H)
  if(GAZED_HAVE_VIDEODEV2_H)
    message(STATUS "gazed: linux/videodev2.h found: V4L2 camera backend (v4l2:) ON")
    file(GLOB GAZED_HAL_V4L2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/*.cpp)
    list(APPEND GAZED_HAL_SOURCES ${GAZED_HAL_V4L2_SOURCES})
  else()
    message(STATUS "gazed: linux/videodev2.h not found: V4L2 camera backend OFF "
      "(apt-get install linux-libc-dev)")
    set(GAZED_WITH_V4L2 OFF)
    set(GAZED_WITH_V4L2 OFF PARENT_SCOPE)  # tests/ sees it too
  endif()
endif()

add_library(gazed_hal STATIC ${GAZED_HAL_SOURCES})
target_include_directories(gazed_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed_hal PUBLIC ${OpenCV_LIBS})
target_include_directories(gazed_hal PUBLIC ${OpenCV_INCLUDE_DIRS})
if(GAZED_WITH_V4L2)
  target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_V4L2=1)
endif()
