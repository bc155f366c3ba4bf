autopilot_add_test(safety_test
  SOURCES input_check_test.cpp supervisor_test.cpp operator_commands_test.cpp
  LABELS unit
  DEPS autopilot::safety)
