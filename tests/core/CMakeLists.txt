# Labelled tsan too: the tsan preset builds and runs these under ThreadSanitizer.
autopilot_add_test(core_test
  SOURCES
    channel_test.cpp
    clock_status_test.cpp
    config_test.cpp
    histogram_test.cpp
    runner_test.cpp
  LABELS unit tsan
  DEPS autopilot::core)
