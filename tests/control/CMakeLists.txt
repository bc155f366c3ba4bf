autopilot_add_test(control_test
  SOURCES drive_gate_test.cpp
  LABELS unit
  DEPS autopilot::control)

autopilot_add_test(control_path_follower_test
  SOURCES path_follower_test.cpp
  LABELS unit
  DEPS autopilot::control autopilot::sim_vehicle)

autopilot_add_test(control_drive_behaviour_test
  SOURCES drive_behaviour_test.cpp
  LABELS unit
  DEPS autopilot::control)

# The drive_gate node through its channels.
autopilot_add_test(control_drive_gate_node_test
  SOURCES drive_gate_node_test.cpp
  LABELS unit
  DEPS autopilot::control_node)
