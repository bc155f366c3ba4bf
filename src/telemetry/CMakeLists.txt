autopilot_add_module(telemetry
  SOURCES
    lcm_sink.cpp
    foxglove_view.cpp
    lcm_types.cpp
    log_compare.cpp
    mcap_export.cpp
    mcap_writer.cpp
    replay_source.cpp
    telemetry_task.cpp
  PUBLIC_DEPS autopilot::core autopilot::msgs JsonCpp::JsonCpp
  PRIVATE_DEPS autopilot_msgs_definitions PkgConfig::ZSTD ZLIB::ZLIB)
