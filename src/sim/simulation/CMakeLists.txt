autopilot_add_module(sim
  SOURCES simulation.cpp
  PUBLIC_DEPS autopilot::core autopilot::sim_world autopilot::sim_vehicle autopilot::sim_mega
              autopilot::sim_gnss autopilot::drivers_ydlidar autopilot::drivers_nmea)
