# The control socket end to end: the real gazed on the bundled replay, driven
# by the real gazectl (tests/integration/test_control_daemon.cpp).
if(TARGET test_control_daemon AND TARGET gazectl)
  target_compile_definitions(test_control_daemon PRIVATE GAZECTL_BIN="$<TARGET_FILE:gazectl>")
  add_dependencies(test_control_daemon gazectl)
  set_tests_properties(test_control_daemon PROPERTIES TIMEOUT 300)
endif()
