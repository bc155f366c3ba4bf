# The fleet row: orders as signed goals, state from the robot's channels (the LCM types).
autopilot_add_module(fleet_node
  SOURCES fleet_node.cpp
  PUBLIC_DEPS autopilot::fleet autopilot::safety autopilot::safety_node autopilot::core
              autopilot::msgs)
