autopilot_add_test(safety_test
  SOURCES input_check_test.cpp supervisor_test.cpp operator_commands_test.cpp
  LABELS unit
  DEPS autopilot::safety)

# The safety_supervisor node through its channels.
autopilot_add_test(safety_node_test
  SOURCES supervisor_node_test.cpp
  LABELS unit
  DEPS autopilot::safety_node)
