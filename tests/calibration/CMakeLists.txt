autopilot_add_test(calibration_test
  SOURCES sphere_fit_test.cpp
  LABELS unit
  DEPS autopilot::calibration)
