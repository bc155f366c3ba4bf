autopilot_add_module(sim_vehicle
  SOURCES vehicle.cpp
  PUBLIC_DEPS autopilot::core)
