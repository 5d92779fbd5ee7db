# Kiosk attention end to end (label "scenario"): a gazed-make-sequence
# recording replayed by the real gazed, its attention events against the
# ground truth. And the MQTT test of the daemon's attention events needs the
# same definitions.
set(GAZED_ATTENTION_DEFS
  GAZED_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  GAZED_BINARY_DIR="${PROJECT_BINARY_DIR}"
  GAZED_TOOL_EMULATOR="${GAZED_TOOL_EMULATOR}"
  GAZED_BIN="$<TARGET_FILE:gazed>")
add_executable(test_attention_scenario ${CMAKE_CURRENT_SOURCE_DIR}/scenario/test_attention_scenario.cpp)
target_link_libraries(test_attention_scenario PRIVATE gazed_runtime GTest::gtest GTest::gtest_main)
target_compile_definitions(test_attention_scenario PRIVATE ${GAZED_ATTENTION_DEFS})
add_dependencies(test_attention_scenario gazed)
if(TARGET gazed-make-sequence)
  add_dependencies(test_attention_scenario gazed-make-sequence)
endif()
add_test(NAME test_attention_scenario COMMAND test_attention_scenario)
set_tests_properties(test_attention_scenario PROPERTIES LABELS scenario TIMEOUT 900
  SKIP_RETURN_CODE ${GAZED_SKIP_CODE})
# tests/mqtt/test_mqtt_attention_daemon.cpp (registered by tests/mqtt.cmake,
# included before this file) runs gazed and gazed-make-sequence.
if(TARGET test_mqtt_attention_daemon)
  target_compile_definitions(test_mqtt_attention_daemon PRIVATE ${GAZED_ATTENTION_DEFS})
  add_dependencies(test_mqtt_attention_daemon gazed)
  if(TARGET gazed-make-sequence)
    add_dependencies(test_mqtt_attention_daemon gazed-make-sequence)
  endif()
endif()
