autopilot_add_test(sim_mega_test
  SOURCES mega_model_test.cpp
  LABELS unit
  DEPS autopilot::sim_mega)
