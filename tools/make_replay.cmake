# gazed-make-replay and the bundled replay: a real face photo animated into a
# short gazed recording at build time, for the daemon's and the tests' SITL.
add_executable(gazed-make-replay ${CMAKE_CURRENT_LIST_DIR}/make_replay.cpp)
target_link_libraries(gazed-make-replay PRIVATE gazed_hal ${OpenCV_LIBS})

set(GAZED_REPLAY_PHOTO "/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg"
    CACHE FILEPATH "face photo animated into the bundled replay (Debian python-matplotlib-data)")

if(EXISTS "${GAZED_REPLAY_PHOTO}")
  set(gazed_bundled_replay_file "${PROJECT_BINARY_DIR}/replay/grace_hopper.gzrec")
  add_custom_command(
    OUTPUT "${gazed_bundled_replay_file}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${PROJECT_BINARY_DIR}/replay"
    COMMAND gazed-make-replay --photo "${GAZED_REPLAY_PHOTO}" --out "${gazed_bundled_replay_file}"
            --frames 90 --fps 30 --width 640 --height 480 --seed 1
    DEPENDS gazed-make-replay "${GAZED_REPLAY_PHOTO}"
    COMMENT "Making the bundled replay ${gazed_bundled_replay_file}"
    VERBATIM)
  add_custom_target(gazed_bundled_replay ALL DEPENDS "${gazed_bundled_replay_file}")
  set(GAZED_BUNDLED_REPLAY "${gazed_bundled_replay_file}" CACHE INTERNAL
      "the bundled replay recording, made at build time by gazed_bundled_replay")
  message(STATUS "gazed: bundled replay ${gazed_bundled_replay_file} from ${GAZED_REPLAY_PHOTO}")
else()
  set(GAZED_BUNDLED_REPLAY "" CACHE INTERNAL "no bundled replay: the face photo is missing")
  message(WARNING "gazed: face photo ${GAZED_REPLAY_PHOTO} not found: the bundled replay "
    "(target gazed_bundled_replay) is skipped. Install it "
    "(apt-get install python-matplotlib-data) or set GAZED_REPLAY_PHOTO.")
endif()
