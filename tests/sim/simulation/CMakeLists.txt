autopilot_add_test(sim_simulation_test
  SOURCES simulation_test.cpp
  LABELS unit
  DEPS autopilot::sim autopilot::drivers_link ${GeographicLib_LIBRARIES})
target_include_directories(sim_simulation_test SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
