# Kernel lab: the hardware backends against real kernel drivers (vivid, ...)
# in a Debian kernel booted under qemu (tests/kernel-lab/run-kernel-lab.sh).
# Label "kernel-lab"; exit 77 (skipped) only where qemu cannot run at all.
# `ctest -LE kernel-lab` leaves these out.
if(GAZED_WITH_V4L2)
  add_executable(gazed-v4l2-check ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/v4l2_capture_check.cpp)
  target_link_libraries(gazed-v4l2-check PRIVATE gazed_hal)

  add_test(NAME kernel_lab_v4l2_vivid
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/run-kernel-lab.sh
            --build-dir ${PROJECT_BINARY_DIR}
            $<TARGET_FILE:gazed-v4l2-check>
            "${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_daemon_v4l2_check.sh $<TARGET_FILE:gazed>"
            "${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_daemon_unplug_check.sh $<TARGET_FILE:gazed>")
  set_tests_properties(kernel_lab_v4l2_vivid PROPERTIES
    LABELS kernel-lab
    SKIP_RETURN_CODE ${GAZED_SKIP_CODE}
    TIMEOUT 600
    # One qemu at a time: the lab's cache under the build dir is shared.
    RESOURCE_LOCK gazed_kernel_lab)
else()
  message(STATUS "gazed: V4L2 backend OFF: kernel_lab_v4l2_vivid not registered")
endif()
