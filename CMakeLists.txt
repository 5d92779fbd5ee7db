cmake_minimum_required(VERSION 3.25)
project(gazed VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

# Each optional dependency has an option; a missing library turns its part off
# with a message, never a broken build.
option(GAZED_WITH_DLIB       "dlib: face detector and reference landmark predictor" ON)
option(GAZED_WITH_SYSTEMD    "libsystemd: sd_notify readiness and watchdog" ON)
option(GAZED_BUILD_TESTS     "GoogleTest unit and integration tests" ON)
option(GAZED_BUILD_BENCH     "gazed-bench (Google Benchmark not required)" ON)

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)

if(GAZED_WITH_DLIB)
  find_package(dlib QUIET)
  if(dlib_FOUND)
    message(STATUS "gazed: dlib ${dlib_VERSION} found: face detector and reference predictor ON")
  else()
    message(FATAL_ERROR "gazed: dlib not found (apt-get install libdlib-dev libdlib-data). "
      "dlib is needed for face acquisition; there is no other detector yet.")
  endif()
endif()

if(GAZED_WITH_SYSTEMD)
  pkg_check_modules(SYSTEMD IMPORTED_TARGET libsystemd)
  if(SYSTEMD_FOUND)
    message(STATUS "gazed: libsystemd found: sd_notify readiness and watchdog ON")
  else()
    message(STATUS "gazed: libsystemd not found: sd_notify OFF (apt-get install libsystemd-dev)")
    set(GAZED_WITH_SYSTEMD OFF)
  endif()
endif()

set(GAZED_DLIB_LANDMARK_MODEL "/usr/share/dlib/shape_predictor_68_face_landmarks.dat"
    CACHE FILEPATH "dlib 68-point landmark model (Debian libdlib-data)")
set(GAZED_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "real evaluation data, read in place; tests skip where it is absent")

# Exact float reproduction of dlib's arithmetic needs no fused multiply-add
# contraction (aarch64 would otherwise fuse).
# The replay the daemon falls back to when no camera is present: made at build
# time from a real photo that a Debian package ships (tools/make_replay.cmake).
set(GAZED_BUNDLED_REPLAY "${PROJECT_BINARY_DIR}/replay/grace_hopper.gzrec")

add_compile_options(-Wall -Wextra -Wno-unused-parameter -ffp-contract=off)

add_subdirectory(algo)
add_subdirectory(hal)
add_subdirectory(daemon)
add_subdirectory(tools)

if(GAZED_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
