# Kernel lab: the blink switch (issue 5) end to end against real drivers, in
# one boot (tests/kernel-lab/gazed_blink_check.sh): gazed-make-sequence makes
# a sequence with one deliberate blink between two ordinary ones on the host
# at test time; in the guest the real gazed replays it with [blink] on, the
# gesture on a gpio-sim line (gazed-gpio-sim-check gesture measures the pulse)
# and on joystick button 2 of the USB gadget (read back on the host-side
# hidraw by gazed-hid-check read): one pulse of press_ms and one press and
# release, both from the frame where results.jsonl says the blink completed.
if(GAZED_WITH_GPIOD AND GAZED_WITH_HIDG AND GAZED_WITH_UHID AND GAZED_WITH_HIDAPI
   AND TARGET gazed AND TARGET gazed-make-sequence)
  add_test(NAME kernel_lab_blink
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kernel-lab/gazed_blink_check.sh host
            ${PROJECT_BINARY_DIR} $<TARGET_FILE:gazed-make-sequence> $<TARGET_FILE:gazed>
            $<TARGET_FILE:gazed-gpio-sim-check> $<TARGET_FILE:gazed-hid-check>
            ${PROJECT_SOURCE_DIR}/config/gazed-usb-gadget.sh blink)
  # The landmark and eye models load in ~1 min under TCG, then 138 frames
  # with the eye stage.
  set_tests_properties(kernel_lab_blink PROPERTIES
    LABELS kernel-lab SKIP_RETURN_CODE ${GAZED_SKIP_CODE} TIMEOUT 1200
    RESOURCE_LOCK gazed_kernel_lab
    ENVIRONMENT "GAZED_LAB_TEST_TIMEOUT=600;GAZED_LAB_TIMEOUT=720")
  add_dependencies(gazed-gpio-sim-check gazed-make-sequence)
  # A hand run with two builds beside it (guest 188 s): exactly 1 gesture, a pulse of
  # 103.0 ms on the line for press_ms 100, 1.1 ms after frame 77's sinks.
  # On a more loaded host the release came 34.5 ms late once: the gesture mode
  # allows a late release (gpio_sim_check.cpp, kGestureLateMs); the width's
  # precision is the pulse mode's to hold.
else()
  message(STATUS "gazed: gpiod, a HID backend or gazed-make-sequence missing: kernel_lab_blink not registered")
endif()
