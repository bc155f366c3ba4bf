autopilot_add_module(control
  SOURCES
    drive_gate.cpp
  PUBLIC_DEPS autopilot::core)
