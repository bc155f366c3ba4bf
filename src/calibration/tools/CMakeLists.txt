# The tools behind `autopilot calibrate ...`: file and serial I/O around the calibration cores.
autopilot_add_module(calibration_tools
  SOURCES calibration_tools.cpp steering_tool.cpp
  PUBLIC_DEPS autopilot::calibration autopilot::drivers_link
  PRIVATE_DEPS autopilot::drivers_serial autopilot::dep_opencv)
