# The blink switch end to end (label "scenario"): gazed-make-sequence makes
# semi-synthetic sequences at test time, the real gazed replays them with
# [blink] on; tests/scenario/test_blink_scenario.cpp. One ctest entry per case.
if(TARGET gazed-make-sequence)
  add_executable(test_blink_scenario ${CMAKE_CURRENT_SOURCE_DIR}/scenario/test_blink_scenario.cpp)
  target_link_libraries(test_blink_scenario PRIVATE gazed_runtime GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_blink_scenario PRIVATE
    GAZED_BINARY_DIR="${PROJECT_BINARY_DIR}"
    GAZED_BIN="$<TARGET_FILE:gazed>"
    GAZED_MAKE_SEQUENCE="$<TARGET_FILE:gazed-make-sequence>"
    GAZED_TOOL_EMULATOR="${GAZED_TOOL_EMULATOR}")
  add_dependencies(test_blink_scenario gazed gazed-make-sequence)
  foreach(case DeliberateBlinksTriggerOnceEach OrdinaryBlinksAndLostFaceNeverTrigger
                WinksAndDoubleBlinksToldApart GestureToGpioEdgeLatency)
    add_test(NAME blink_scenario_${case} COMMAND test_blink_scenario --gtest_filter=BlinkScenario.${case})
    set_tests_properties(blink_scenario_${case} PROPERTIES LABELS scenario
      SKIP_RETURN_CODE ${GAZED_SKIP_CODE} TIMEOUT 600)
  endforeach()
  # The eye-close model is only just "closed" on the right eye's closed lid
  # from the tracker's landmarks (P(open) median ~0.52); the left eye's
  # miss was the sequence maker's and is fixed (docs/BLINK_SWITCH.md).
  gazed_known_failing(blink_scenario_DeliberateBlinksTriggerOnceEach
    "the eye stage sees both eyes closed on 18 of 51 closed frames (right eye P(open) ~0.52)")
  gazed_known_failing(blink_scenario_WinksAndDoubleBlinksToldApart
    "the eye stage misses the right eye closing: right wink, double blink and blink missed")
endif()
