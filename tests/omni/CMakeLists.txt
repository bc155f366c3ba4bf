autopilot_add_test(omni_test
  SOURCES catadioptric_test.cpp
  LABELS unit
  DEPS autopilot::omni)
