# Offline tools: each tools/<name>.cmake defines its own targets.
file(GLOB GAZED_TOOL_CMAKES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(tool_cmake ${GAZED_TOOL_CMAKES})
  include(${tool_cmake})
endforeach()
