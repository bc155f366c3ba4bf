autopilot_add_module(core
  SOURCES
    channel.cpp
    channel_registry.cpp
    config.cpp
    histogram.cpp
    private_file.cpp
    runner.cpp
    status.cpp
    task.cpp
    time.cpp
    wall_clock.cpp
  PUBLIC_DEPS Threads::Threads
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
