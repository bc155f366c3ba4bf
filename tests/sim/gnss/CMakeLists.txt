autopilot_add_test(sim_gnss_test
  SOURCES gnss_receiver_model_test.cpp
  LABELS unit
  DEPS autopilot::sim_gnss autopilot::drivers_nmea ${GeographicLib_LIBRARIES})
target_include_directories(sim_gnss_test SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
