# Kernel lab: the libcamera backend against vimc (a media-controller camera,
# what libcamera's own tests use) in a Debian kernel under qemu, with
# systemd-udevd running (libcamera finds no camera without it). Needs
# Debian's libcamera-ipa (the vimc pipeline loads its IPA module).
# Label kernel-lab; exit 77 only where qemu cannot run at all.
if(GAZED_WITH_LIBCAMERA)
  add_executable(gazed-libcamera-check
    ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/libcamera_capture_check.cpp)
  target_link_libraries(gazed-libcamera-check PRIVATE gazed_hal)

  add_test(NAME kernel_lab_libcamera_vimc
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/run-kernel-lab.sh
            --build-dir ${PROJECT_BINARY_DIR} --udevd
            "$<TARGET_FILE:gazed-libcamera-check> --frames 30"
            "${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_daemon_libcamera_check.sh $<TARGET_FILE:gazed> libcamera"
            "${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_daemon_libcamera_check.sh $<TARGET_FILE:gazed> auto")
  set_tests_properties(kernel_lab_libcamera_vimc PROPERTIES
    LABELS kernel-lab
    SKIP_RETURN_CODE ${GAZED_SKIP_CODE}
    # A cold lab cache builds vimc first; the lock may wait for another run.
    TIMEOUT 1200
    RESOURCE_LOCK gazed_kernel_lab)
else()
  message(STATUS "gazed: libcamera backend OFF: kernel_lab_libcamera_vimc not registered")
endif()

# Unplug: vimc unbound while streaming, then bound again, through the
# backend (acquire() Error within about 0.5 s, reopen() false while it is
# gone, frames again after) and through the real gazed (it goes on to its
# frame count, one camera reopen). libcamera 0.0.3 cannot stop or free a
# camera whose device vanished while streaming; that camera dies with its
# gazed-libcamera-helper, and reopen() starts a new one.
if(GAZED_WITH_LIBCAMERA)
  add_test(NAME kernel_lab_libcamera_unplug
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/run-kernel-lab.sh
            --build-dir ${PROJECT_BINARY_DIR} --udevd
            "$<TARGET_FILE:gazed-libcamera-check> --unplug"
            "${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_daemon_libcamera_check.sh $<TARGET_FILE:gazed> unplug")
  set_tests_properties(kernel_lab_libcamera_unplug PROPERTIES
    LABELS kernel-lab
    SKIP_RETURN_CODE ${GAZED_SKIP_CODE}
    TIMEOUT 1200
    RESOURCE_LOCK gazed_kernel_lab)
endif()
