autopilot_add_module(telemetry
  SOURCES
    lcm_sink.cpp
    log_compare.cpp
    replay_source.cpp
    telemetry_task.cpp
  PUBLIC_DEPS autopilot::core autopilot::msgs)
