autopilot_add_test(mapping_occupancy_window_test
  SOURCES occupancy_window_test.cpp
  LABELS unit
  DEPS autopilot::mapping)
