# The navigation rows (costmap, local_planner, path_controller, mission) behind their channels;
# in the simulator the mission's scoring and report too (sim_mission).
autopilot_add_module(planning_node
  SOURCES
    navigation_controller.cpp
    navigation_costmap.cpp
    navigation_graph.cpp
    navigation_mission.cpp
    navigation_planner.cpp
  PUBLIC_DEPS autopilot::config autopilot::planning autopilot::mapping autopilot::mapping_route
              autopilot::mapping_route_tool autopilot::control autopilot::perception
              autopilot::estimation_robot autopilot::sim_world autopilot::sim_mission
              autopilot::msgs)
