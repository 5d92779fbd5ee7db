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
endif()
