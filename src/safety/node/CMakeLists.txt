# The safety_supervisor row: the Supervisor core behind its channels (the LCM types).
autopilot_add_module(safety_node
  SOURCES supervisor_node.cpp
  PUBLIC_DEPS autopilot::safety autopilot::core autopilot::msgs)
