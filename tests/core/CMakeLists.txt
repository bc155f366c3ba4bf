# The tsan preset builds only this test and runs it under ThreadSanitizer.
autopilot_add_test(core_test
  SOURCES
    angles_test.cpp
    channel_test.cpp
    clock_status_test.cpp
    config_test.cpp
    histogram_test.cpp
    runner_test.cpp
  LABELS unit
  DEPS autopilot::core)
