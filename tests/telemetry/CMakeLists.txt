autopilot_add_test(telemetry_test
  SOURCES telemetry_test.cpp
  LABELS unit
  DEPS autopilot::telemetry)
