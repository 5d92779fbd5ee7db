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
  # With the EAR fusion and the default detector upsampling the deliberate
  # blink is seen (a hand run on a loaded host: exactly 1 gesture, the
  # pulse rose 4.8 ms after frame 77's processing), but the check failed on
  # the pulse width under TCG: 134.5 ms on the line for press_ms 100
  # (gazed's own figure 108.6 ms; the check allows 15 ms plus sampling).
  gazed_known_failing(kernel_lab_blink
    "under TCG on a loaded host the pulse measured 134.5 ms for press_ms 100 (blink detected, 1 gesture)")
else()
  message(STATUS "gazed: gpiod, a HID backend or gazed-make-sequence missing: kernel_lab_blink not registered")
endif()
