autopilot_add_test(sim_vehicle_test
  SOURCES vehicle_test.cpp
  LABELS unit
  DEPS autopilot::sim_vehicle)
