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
    list(FILTER GAZED_HAL_V4L2_SOURCES EXCLUDE REGEX "mjpeg_decoder\\.cpp$")
    list(APPEND GAZED_HAL_SOURCES ${GAZED_HAL_V4L2_SOURCES})
  else()
    message(STATUS "gazed: linux/videodev2.h not found: V4L2 camera backend OFF "
      "(apt-get install linux-libc-dev)")
    set(GAZED_WITH_V4L2 OFF)
    set(GAZED_WITH_V4L2 OFF PARENT_SCOPE)  # tests/ sees it too
  endif()
endif()

# MJPEG for the V4L2 backend: decoded straight to grey by libturbojpeg
# (libturbojpeg0-dev); without it v4l2: takes GREY, YUYV and NV12 only.
option(GAZED_WITH_MJPEG "MJPEG decoding for v4l2: (needs libturbojpeg)" ON)
set(GAZED_WITH_TURBOJPEG OFF)
if(GAZED_WITH_MJPEG)
  pkg_check_modules(TURBOJPEG IMPORTED_TARGET libturbojpeg)
  if(TURBOJPEG_FOUND)
    message(STATUS "gazed: libturbojpeg ${TURBOJPEG_VERSION} found: MJPEG for v4l2: ON")
    set(GAZED_WITH_TURBOJPEG ON)
    list(APPEND GAZED_HAL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/mjpeg_decoder.cpp)
  else()
    message(STATUS "gazed: libturbojpeg not found: MJPEG for v4l2: OFF "
      "(apt-get install libturbojpeg0-dev)")
  endif()
endif()
set(GAZED_WITH_TURBOJPEG ${GAZED_WITH_TURBOJPEG} PARENT_SCOPE)

# The libcamera backend (hal/libcamera): Debian's libcamera-dev (0.0.3 API),
# found by pkg-config; without it libcamera: is left out.
option(GAZED_WITH_LIBCAMERA "libcamera camera backend (hal/libcamera, needs libcamera-dev)" ON)
if(GAZED_WITH_LIBCAMERA)
  pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
  if(LIBCAMERA_FOUND)
    message(STATUS "gazed: libcamera ${LIBCAMERA_VERSION} found: libcamera camera backend (libcamera:) ON")
    file(GLOB GAZED_HAL_LIBCAMERA_SOURCES CONFIGURE_DEPENDS
         ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/*.cpp)
    list(APPEND GAZED_HAL_SOURCES ${GAZED_HAL_LIBCAMERA_SOURCES})
  else()
    message(STATUS "gazed: libcamera not found: libcamera camera backend OFF "
      "(apt-get install libcamera-dev)")
    set(GAZED_WITH_LIBCAMERA OFF)
    set(GAZED_WITH_LIBCAMERA OFF PARENT_SCOPE)
  endif()
endif()

# HID outputs (hal/hid.h): hidg (USB gadget /dev/hidgN, plain POSIX), uhid
# (needs linux/uhid.h) and hidapi (an external USB HID bridge, needs
# libhidapi-dev); each is left out where its header or library is missing.
option(GAZED_WITH_HIDG "USB gadget HID backend (hal/hidg, /dev/hidgN)" ON)
option(GAZED_WITH_UHID "uhid HID backend (hal/uhid, needs linux/uhid.h)" ON)
option(GAZED_WITH_HIDAPI "hidapi HID bridge backend (hal/hidapi, needs libhidapi-dev)" ON)
if(GAZED_WITH_HIDG)
  list(APPEND GAZED_HAL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/hidg/hidg_device.cpp)
endif()
if(GAZED_WITH_UHID)
  include(CheckIncludeFileCXX)
  check_include_file_cxx(linux/uhid.h GAZED_HAVE_UHID_H)
  if(GAZED_HAVE_UHID_H)
    list(APPEND GAZED_HAL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/uhid/uhid_device.cpp)
  else()
    message(STATUS "gazed: linux/uhid.h not found: uhid HID backend OFF (apt-get install linux-libc-dev)")
    set(GAZED_WITH_UHID OFF)
    set(GAZED_WITH_UHID OFF PARENT_SCOPE)
  endif()
endif()
if(GAZED_WITH_HIDAPI)
  pkg_check_modules(HIDAPI IMPORTED_TARGET hidapi-hidraw)
  if(HIDAPI_FOUND)
    list(APPEND GAZED_HAL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/hidapi/hidapi_device.cpp)
  else()
    message(STATUS "gazed: hidapi-hidraw not found: hidapi HID backend OFF (apt-get install libhidapi-dev)")
    set(GAZED_WITH_HIDAPI OFF)
    set(GAZED_WITH_HIDAPI OFF PARENT_SCOPE)
  endif()
endif()
message(STATUS "gazed: HID backends: hidg ${GAZED_WITH_HIDG}, uhid ${GAZED_WITH_UHID}, hidapi ${GAZED_WITH_HIDAPI}")

# GPIO: the simulated backend (hal/gpiosim) always; the libgpiod backend
# (hal/gpiod) with Debian's libgpiod-dev (1.6 C API), found by pkg-config.
file(GLOB GAZED_HAL_GPIOSIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpiosim/*.cpp)
list(APPEND GAZED_HAL_SOURCES ${GAZED_HAL_GPIOSIM_SOURCES})
option(GAZED_WITH_GPIOD "libgpiod GPIO backend (hal/gpiod, needs libgpiod-dev)" ON)
if(GAZED_WITH_GPIOD)
  pkg_check_modules(GPIOD IMPORTED_TARGET libgpiod)
  if(GPIOD_FOUND AND GPIOD_VERSION VERSION_LESS 2)
    message(STATUS "gazed: libgpiod ${GPIOD_VERSION} found: GPIO backend (gpiod:) ON")
    file(GLOB GAZED_HAL_GPIOD_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpiod/*.cpp)
    list(APPEND GAZED_HAL_SOURCES ${GAZED_HAL_GPIOD_SOURCES})
  else()
    message(STATUS "gazed: libgpiod 1.x not found: GPIO backend (gpiod:) OFF "
      "(apt-get install libgpiod-dev)")
    set(GAZED_WITH_GPIOD OFF)
  endif()
endif()
set(GAZED_WITH_GPIOD ${GAZED_WITH_GPIOD} PARENT_SCOPE)  # tests/ sees it too

add_library(gazed_hal STATIC ${GAZED_HAL_SOURCES})
target_include_directories(gazed_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(gazed_hal PUBLIC ${OpenCV_LIBS})
target_include_directories(gazed_hal PUBLIC ${OpenCV_INCLUDE_DIRS})
if(GAZED_WITH_V4L2)
  target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_V4L2=1)
endif()
if(GAZED_WITH_TURBOJPEG)
  target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_TURBOJPEG=1)
  target_link_libraries(gazed_hal PUBLIC PkgConfig::TURBOJPEG)
endif()
if(GAZED_WITH_LIBCAMERA)
  target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_LIBCAMERA=1)
  target_link_libraries(gazed_hal PUBLIC PkgConfig::LIBCAMERA)
endif()
foreach(hid_backend HIDG UHID HIDAPI)
  if(GAZED_WITH_${hid_backend})
    target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_${hid_backend}=1)
  endif()
endforeach()
if(GAZED_WITH_HIDAPI)
  target_link_libraries(gazed_hal PUBLIC PkgConfig::HIDAPI)
endif()
if(GAZED_WITH_GPIOD)
  target_compile_definitions(gazed_hal PUBLIC GAZED_WITH_GPIOD=1)
  target_link_libraries(gazed_hal PUBLIC PkgConfig::GPIOD)
endif()

# libcamera runs in gazed-libcamera-helper, one process per camera
# (hal/libcamera/libcamera_process_camera.h): installed to LIBEXECDIR/gazed,
# found there, beside the running program, or in this build tree.
if(GAZED_WITH_LIBCAMERA)
  # Only the in-process backend, compiled again here, so that gazed_hal
  # can depend on the helper without a cycle.
  add_executable(gazed-libcamera-helper libcamera/helper/gazed_libcamera_helper.cpp
    libcamera/libcamera_camera.cpp libcamera/gray_convert.cpp)
  target_include_directories(gazed-libcamera-helper PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(gazed-libcamera-helper PRIVATE PkgConfig::LIBCAMERA)
  install(TARGETS gazed-libcamera-helper RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/gazed)
  target_compile_definitions(gazed_hal PRIVATE
    GAZED_BUILD_DIR="${PROJECT_BINARY_DIR}"
    GAZED_LIBCAMERA_HELPER_BUILD="$<TARGET_FILE:gazed-libcamera-helper>"
    GAZED_LIBCAMERA_HELPER_INSTALLED="${CMAKE_INSTALL_FULL_LIBEXECDIR}/gazed/gazed-libcamera-helper")
  # Whoever links the backend runs the helper, so it is built with them.
  add_dependencies(gazed_hal gazed-libcamera-helper)
endif()
