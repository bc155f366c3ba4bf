autopilot_add_module(omni
  SOURCES catadioptric.cpp
  PUBLIC_DEPS autopilot::core
  PRIVATE_DEPS autopilot::dep_opencv)

# The tool behind `autopilot omni`: image files around the model.
autopilot_add_module(omni_tool
  SOURCES omni_tool.cpp
  PUBLIC_DEPS autopilot::omni
  PRIVATE_DEPS autopilot::dep_opencv)
