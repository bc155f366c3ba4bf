autopilot_add_test(sim_faults_test
  SOURCES faults_test.cpp
  LABELS unit
  DEPS autopilot::sim_mission autopilot::sim autopilot::drivers_nmea)
