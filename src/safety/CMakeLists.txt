autopilot_add_module(safety
  SOURCES input_check.cpp
  PUBLIC_DEPS autopilot::core)
