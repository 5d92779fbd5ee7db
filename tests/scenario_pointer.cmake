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
  # `pointer_scenario make DIR ARGN` as the fixture pointer_NAME_sequence.
  function(pointer_scenario_sequence name dir)
    add_test(NAME pointer_scenario_${name}_sequence COMMAND pointer_scenario make ${dir} ${ARGN})
    set_tests_properties(pointer_scenario_${name}_sequence PROPERTIES LABELS scenario
      FIXTURES_SETUP pointer_${name}_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
  endfunction()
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
  # (skipped where absent). Its calibration and, since the calibration
  # leaves out an outlier target (docs/POINTER.md, "Outlier targets"), its
  # test fixations meet their limits (_fixations checks only those); its
  # jitter and lag do not (_pointing).
  add_test(NAME pointer_scenario_gaze_fixations
    COMMAND pointer_scenario run ${pointer_scenario_dir} gaze fixations)
  set_tests_properties(pointer_scenario_gaze_fixations PROPERTIES LABELS scenario
    FIXTURES_REQUIRED pointer_sequence SKIP_RETURN_CODE 77 TIMEOUT 900)
  gazed_known_failing(pointer_scenario_gaze_pointing "jitter 28 px, lag 0.32 s, limits 8 px, 0.25 s (test fixations 48 / 67 px within)")
  # The same face with the head kept still (a user who cannot turn it):
  # - _calibration: [eyes] gaze_edge_weight = 6 (docs/EYE_PIPELINE.md, "Edges
  #   in iris radii");
  # - _fixations, _limbus_calibration and _pointing: the settings gazed.toml
  #   gives for that user: the limbus fit's height and the two-eye test
  #   without the eyes' steady vertical disparity ("The limbus fit's height"),
  #   [tracker] reframe_iou = 0.6 and [pointer] fixation_radius_px = 150
  #   (docs/POINTER.md, "Re-framing"): the test fixations' error, the
  #   calibration, and every pointing limit, whose lag this seed misses
  #   (12 of 13 seeds within every limit, seed 5 not).
  set(pointer_still_dir ${PROJECT_BINARY_DIR}/pointer_scenario_still)
  pointer_scenario_sequence(still ${pointer_still_dir} 5 still)
  set(still_head_eyes "gaze_centre = \"limbus_height\"\ntwo_eye_disparity_frames = 50\ngaze_edge_weight = 6")
  set(still_head_env "GAZED_SCENARIO_EYES_KEYS=${still_head_eyes};GAZED_SCENARIO_TRACKER_KEYS=reframe_iou = 0.6;GAZED_SCENARIO_POINTER_KEYS=fixation_radius_px = 150")
  foreach(variant calibration fixations limbus_calibration pointing)
    set(checks ${variant})
    set(env "${still_head_env}")
    if(variant STREQUAL "calibration")
      set(env "GAZED_SCENARIO_EYES_KEYS=gaze_edge_weight = 6")
    elseif(variant STREQUAL "limbus_calibration")
      set(checks calibration)
    endif()
    add_test(NAME pointer_scenario_gaze_still_${variant}
      COMMAND pointer_scenario run ${pointer_still_dir} gaze ${checks})
    set_tests_properties(pointer_scenario_gaze_still_${variant} PROPERTIES LABELS scenario
      FIXTURES_REQUIRED pointer_still_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
      ENVIRONMENT "${env}"
      # The two calibration runs write the same DIR/gaze-calibration.
      RESOURCE_LOCK pointer_still_runs)
  endforeach()
  gazed_known_failing(pointer_scenario_gaze_still_pointing "lag 0.35 s, limit 0.25 s (test fixations 40.1 / 87.5 px and jitter 5.5 px within; 12 of 13 seeds within every limit, this one not)")
  # Seed 3 of the same still head, with the same keys: one of the 12 seeds
  # that keep every limit (docs/POINTER.md, "Measured"), so that a change
  # that loses the still-head gaze pointer fails here and not only in a
  # 13-seed evaluation. Every check: the calibration and the pointing.
  set(pointer_still3_dir ${PROJECT_BINARY_DIR}/pointer_scenario_still3)
  pointer_scenario_sequence(still3 ${pointer_still3_dir} 3 still)
  add_test(NAME pointer_scenario_gaze_still3_all
    COMMAND pointer_scenario run ${pointer_still3_dir} gaze all)
  set_tests_properties(pointer_scenario_gaze_still3_all PROPERTIES LABELS scenario
    FIXTURES_REQUIRED pointer_still3_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
    ENVIRONMENT "${still_head_env}")
  # The same still-head calibration, then the head turned by 5 deg yaw and
  # -3 deg pitch for the test fixations (a user who settles differently
  # after calibrating; docs/POINTER.md, "The head moved after the
  # calibration"), and once not turned (0 / 0):
  # - _moved_fixations: the calibration alone, known-failing (the gaze
  #   pointer moves with the head pose);
  # - _drift_pointing: a second recording from the turned head that starts
  #   with the calibration and a drift correction (drift_on_start, one
  #   target at the centre), known-failing: the change at the centre is not
  #   the change at the other targets;
  # - _unmoved_drift_pointing: the drift correction when nothing moved
  #   keeps every limit (before the fit's own centre residual was kept, it
  #   shifted the screen by it: 137 px).
  foreach(turn moved unmoved)
    if(turn STREQUAL "moved")
      set(make_turn 5 -3)
    else()
      set(make_turn 0 0)
    endif()
    pointer_scenario_sequence(${turn} ${PROJECT_BINARY_DIR}/pointer_scenario_${turn} 5 moved ${make_turn})
  endforeach()
  foreach(variant moved_fixations drift_pointing unmoved_drift_pointing)
    set(turn moved)
    if(variant STREQUAL "moved_fixations")
      set(run gaze fixations)
    else()
      set(run gaze-drift all)
      if(variant STREQUAL "unmoved_drift_pointing")
        set(turn unmoved)
      endif()
    endif()
    add_test(NAME pointer_scenario_gaze_${variant}
      COMMAND pointer_scenario run ${PROJECT_BINARY_DIR}/pointer_scenario_${turn} ${run})
    set_tests_properties(pointer_scenario_gaze_${variant} PROPERTIES LABELS scenario
      FIXTURES_REQUIRED pointer_${turn}_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
      ENVIRONMENT "${still_head_env}")
  endforeach()
  gazed_known_failing(pointer_scenario_gaze_moved_fixations "test fixations 128.0 / 174.7 px, limits 60 / 100 px, after a head turn of 5 / -3 deg")
  # _depth_moved_fixations: the same with the eyeballs 4 mm shallower
  # ([eyes] eyeball_depth_mm = -4; docs/POINTER.md, "Eyeball depth"): the
  # test fixations after the turn within their limits (its lag, 0.38 s,
  # is not checked here; 8 of 13 seeds meet every limit).
  add_test(NAME pointer_scenario_gaze_depth_moved_fixations
    COMMAND pointer_scenario run ${PROJECT_BINARY_DIR}/pointer_scenario_moved gaze fixations)
  set_tests_properties(pointer_scenario_gaze_depth_moved_fixations PROPERTIES LABELS scenario
    FIXTURES_REQUIRED pointer_moved_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
    ENVIRONMENT "GAZED_SCENARIO_EYES_KEYS=${still_head_eyes}\neyeball_depth_mm = -4;GAZED_SCENARIO_TRACKER_KEYS=reframe_iou = 0.6;GAZED_SCENARIO_POINTER_KEYS=fixation_radius_px = 150"
    # It and _moved_fixations write the same DIR/gaze-fixations.
    RESOURCE_LOCK pointer_moved_gaze_runs)
  set_tests_properties(pointer_scenario_gaze_moved_fixations PROPERTIES
    RESOURCE_LOCK pointer_moved_gaze_runs)
  gazed_known_failing(pointer_scenario_gaze_drift_pointing "test fixations 106.7 / 136.6 px after the drift correction, limits 60 / 100 px, after a head turn of 5 / -3 deg (1 of 13 seeds within every limit)")
  # The same, with a head sweep at the centre after the validation targets
  # (head_sweep_ms; docs/POINTER.md, "Head compensation"):
  # - _sweep_calibration: the calibration with its compensation;
  # - _sweep_fixations and _sweep_drift_pointing: the compensation alone and
  #   with a drift correction after it, known-failing.
  set(pointer_sweep_dir ${PROJECT_BINARY_DIR}/pointer_scenario_sweep)
  pointer_scenario_sequence(sweep ${pointer_sweep_dir} 5 moved-sweep 5 -3)
  foreach(variant sweep_calibration sweep_fixations sweep_drift_pointing)
    if(variant STREQUAL "sweep_calibration")
      set(run gaze-sweep calibration)
    elseif(variant STREQUAL "sweep_fixations")
      set(run gaze-sweep fixations)
    else()
      set(run gaze-sweep-drift all)
    endif()
    add_test(NAME pointer_scenario_gaze_${variant}
      COMMAND pointer_scenario run ${pointer_sweep_dir} ${run})
    set_tests_properties(pointer_scenario_gaze_${variant} PROPERTIES LABELS scenario
      FIXTURES_REQUIRED pointer_sweep_sequence SKIP_RETURN_CODE 77 TIMEOUT 900
      ENVIRONMENT "${still_head_env}")
  endforeach()
  gazed_known_failing(pointer_scenario_gaze_sweep_fixations "test fixations 77.7 / 138.7 px, limits 60 / 100 px, after a head turn of 5 / -3 deg with the head compensation (128.0 / 174.7 without)")
  gazed_known_failing(pointer_scenario_gaze_sweep_drift_pointing "test fixations 108.0 / 139.4 px with the head compensation and a drift correction, limits 60 / 100 px, after a head turn of 5 / -3 deg")
endif()
