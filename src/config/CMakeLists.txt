# The robot's configuration (every key declared once: unit, range, default, doc) and its
# channel table: what every module's nodes read at start-up.
autopilot_add_module(config
  SOURCES
    app_config.cpp
    channels.cpp
    config_keys.cpp
  PUBLIC_DEPS autopilot::core autopilot::telemetry autopilot::control autopilot::safety
              autopilot::estimation_robot autopilot::perception autopilot::sim
              autopilot::sim_mission
  PRIVATE_DEPS autopilot::calibration)
