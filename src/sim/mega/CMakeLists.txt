autopilot_add_module(sim_mega
  SOURCES mega_model.cpp
  PUBLIC_DEPS autopilot::core autopilot::drivers_link autopilot::sim_vehicle)
