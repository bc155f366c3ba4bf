autopilot_add_module(telemetry
  SOURCES
    lcm_sink.cpp
    foxglove_server.cpp
    foxglove_view.cpp
    lcm_types.cpp
    log_compare.cpp
    mcap_export.cpp
    mcap_writer.cpp
    replay_source.cpp
    telemetry_task.cpp
    ws_transport.cpp
  PUBLIC_DEPS autopilot::core autopilot::msgs JsonCpp::JsonCpp Threads::Threads
  PRIVATE_DEPS autopilot_msgs_definitions PkgConfig::ZSTD ZLIB::ZLIB)
# websocketpp 0.8.2 (Debian 12) is not C++20 code: its one user is built as C++17.
# asio's inlined scheduler trips -Wnull-dereference (flow analysis ignores system headers).
set_source_files_properties(ws_transport.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17;-Wno-null-dereference")
