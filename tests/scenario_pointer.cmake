# Pointer scenarios (label "scenario"): a gazed-make-sequence recording that
# follows the calibration procedure, then the real gazed on it with
# calibrate_on_start, once as a head pointer and once as a gaze pointer.
if(TARGET gazed AND TARGET gazed-make-sequence)
  add_executable(pointer_scenario ${CMAKE_CURRENT_SOURCE_DIR}/scenario/pointer_scenario.cpp)
  target_link_libraries(pointer_scenario PRIVATE gazed_algo)
  target_include_directories(pointer_scenario PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(pointer_scenario PRIVATE
    GAZED_BINARY_DIR="${PROJECT_BINARY_DIR}"
    GAZED_SHARED_DATA="${GAZED_SHARED_DATA}"
    GAZED_TOOL_EMULATOR="${GAZED_TOOL_EMULATOR}"
    GAZED_BIN="$<TARGET_FILE:gazed>")
  add_dependencies(pointer_scenario gazed gazed-make-sequence)
  set(pointer_scenario_dir ${PROJECT_BINARY_DIR}/pointer_scenario)
  add_test(NAME pointer_scenario_sequence COMMAND pointer_scenario make ${pointer_scenario_dir})
  set_tests_properties(pointer_scenario_sequence PROPERTIES LABELS scenario
    FIXTURES_SETUP pointer_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
  add_test(NAME pointer_scenario_wiring COMMAND pointer_scenario wiring ${pointer_scenario_dir})
  set_tests_properties(pointer_scenario_wiring PROPERTIES LABELS scenario
    FIXTURES_REQUIRED pointer_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
  # Per source: the calibration (it completes, validation error and
  # residual) and the pointing after it (test fixations, jitter, lag).
  foreach(source head gaze)
    foreach(checks calibration pointing)
      add_test(NAME pointer_scenario_${source}_${checks}
        COMMAND pointer_scenario run ${pointer_scenario_dir} ${source} ${checks})
      set_tests_properties(pointer_scenario_${source}_${checks} PROPERTIES LABELS scenario
        FIXTURES_REQUIRED pointer_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
    endforeach()
  endforeach()
  # The gaze pointer's recording is of ../shared/data/pupils-dev/0040.jpg
  # (skipped where absent). Its calibration meets its limits; the test
  # fixations miss theirs: the gaze's per-target error of about 2.4 degrees
  # RMS is not taken out by any calibration model tried (docs/POINTER.md).
  gazed_known_failing(pointer_scenario_gaze_pointing "test fixations 74 px mean / 135 px max, jitter 31 px, lag 0.32 s, limits 60 / 100 / 8 px, 0.25 s")
  # The same face with the head kept still (a user who cannot turn it):
  # - _calibration: [eyes] gaze_edge_weight = 6 (docs/EYE_PIPELINE.md, "Edges
  #   in iris radii");
  # - _fixations and _limbus_calibration: the [eyes] settings gazed.toml
  #   gives for that user, the limbus fit's height and the two-eye test
  #   without the eyes' steady vertical disparity as well ("The limbus fit's
  #   height"): the test fixations' error, and the calibration, whose
  #   validation misses its px limit on this seed (12 of 13 seeds within).
  #   Their jitter and lag miss their limits (not checked here).
  set(pointer_still_dir ${PROJECT_BINARY_DIR}/pointer_scenario_still)
  add_test(NAME pointer_scenario_still_sequence
    COMMAND pointer_scenario make ${pointer_still_dir} 5 still)
  set_tests_properties(pointer_scenario_still_sequence PROPERTIES LABELS scenario
    FIXTURES_SETUP pointer_still_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
  set(still_head_eyes "gaze_centre = \"limbus_height\"\ntwo_eye_disparity_frames = 50\ngaze_edge_weight = 6")
  foreach(variant calibration fixations limbus_calibration)
    set(checks ${variant})
    set(eyes_keys "${still_head_eyes}")
    if(variant STREQUAL "calibration")
      set(eyes_keys "gaze_edge_weight = 6")
    elseif(variant STREQUAL "limbus_calibration")
      set(checks calibration)
    endif()
    add_test(NAME pointer_scenario_gaze_still_${variant}
      COMMAND pointer_scenario run ${pointer_still_dir} gaze ${checks})
    set_tests_properties(pointer_scenario_gaze_still_${variant} PROPERTIES LABELS scenario
      FIXTURES_REQUIRED pointer_still_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
      ENVIRONMENT "GAZED_SCENARIO_EYES_KEYS=${eyes_keys}"
      # The two calibration runs write the same DIR/gaze-calibration.
      RESOURCE_LOCK pointer_still_runs)
  endforeach()
  gazed_known_failing(pointer_scenario_gaze_still_limbus_calibration "validation 1.46 deg / 77.3 px, limit 2 deg / 75 px (12 of 13 seeds within)")
endif()
