# The drive_gate row: Decide() behind its channels (the LCM types).
autopilot_add_module(control_node
  SOURCES drive_gate_node.cpp
  PUBLIC_DEPS autopilot::control autopilot::core autopilot::msgs)
