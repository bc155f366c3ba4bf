autopilot_add_test(control_test
  SOURCES drive_gate_test.cpp
  LABELS unit
  DEPS autopilot::control)
