find_package(GTest REQUIRED)
include(GoogleTest)

# Skip code: a test that cannot run here (data absent) exits 77 and ctest
# reports it as skipped, never as passed.
set(GAZED_SKIP_CODE 77)

# A test that starts one of our tools itself prefixes GAZED_TOOL_EMULATOR: in
# a cross build the emulator ctest runs the tests with, else "".
set(GAZED_TOOL_EMULATOR "")
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " GAZED_TOOL_EMULATOR)
  string(APPEND GAZED_TOOL_EMULATOR " ")
endif()

# Unit tests: one executable per tests/unit/test_*.cpp, label "unit".
file(GLOB GAZED_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
foreach(test_source ${GAZED_UNIT_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE gazed_runtime GTest::gtest GTest::gtest_main)
  target_compile_definitions(${test_name} PRIVATE
    GAZED_SHARED_DATA="${GAZED_SHARED_DATA}"
    GAZED_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    GAZED_BINARY_DIR="${PROJECT_BINARY_DIR}"
    GAZED_TOOL_EMULATOR="${GAZED_TOOL_EMULATOR}")
  add_test(NAME ${test_name} COMMAND ${test_name})
  set_tests_properties(${test_name} PROPERTIES LABELS unit SKIP_RETURN_CODE ${GAZED_SKIP_CODE})
endforeach()

# In a cross build the libcamera backend's helper, which it exec()s, runs
# through the emulator too: test_libcamera_errors names a wrapper that does.
if(GAZED_TOOL_EMULATOR AND TARGET gazed-libcamera-helper AND TARGET test_libcamera_errors)
  set(emulated_helper ${CMAKE_CURRENT_BINARY_DIR}/gazed-libcamera-helper-emulated)
  file(GENERATE OUTPUT ${emulated_helper}
    CONTENT "#!/bin/sh\nexec ${GAZED_TOOL_EMULATOR}$<TARGET_FILE:gazed-libcamera-helper> \"$@\"\n"
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
                     WORLD_READ WORLD_EXECUTE)
  set_tests_properties(test_libcamera_errors PROPERTIES
    ENVIRONMENT "GAZED_LIBCAMERA_HELPER=${emulated_helper}")
endif()

# A test that shows a part not working yet (its limits are not met) is
# registered but disabled: ctest lists it as "Not Run (Disabled)", never as
# passed. -DGAZED_RUN_KNOWN_FAILING=ON runs them, e.g. to see their figures.
option(GAZED_RUN_KNOWN_FAILING "Run the tests of parts that do not work yet" OFF)
function(gazed_known_failing test_name why)
  if(NOT GAZED_RUN_KNOWN_FAILING)
    set_tests_properties(${test_name} PROPERTIES DISABLED TRUE)
    message(STATUS "known failing, disabled: ${test_name}: ${why}")
  endif()
endfunction()

# Further tests (integration, ...) each in tests/<name>.cmake.
file(GLOB GAZED_TEST_CMAKES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(test_cmake ${GAZED_TEST_CMAKES})
  include(${test_cmake})
endforeach()
