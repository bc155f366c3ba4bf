autopilot_add_test(planning_local_planner_test
  SOURCES local_planner_test.cpp
  LABELS unit
  DEPS autopilot::planning)

autopilot_add_test(planning_mission_test
  SOURCES mission_test.cpp
  LABELS unit
  DEPS autopilot::planning)

autopilot_add_test(planning_navigation_loop_test
  SOURCES navigation_loop_test.cpp
  LABELS unit
  DEPS autopilot::planning autopilot::control autopilot::sim_vehicle)

autopilot_add_test(planning_arc_check_test
  SOURCES arc_check_test.cpp
  LABELS unit
  DEPS autopilot::planning)

autopilot_add_test(planning_path_smoothing_test
  SOURCES path_smoothing_test.cpp
  LABELS unit
  DEPS autopilot::planning)

# The four navigation rows driven through their channels on a virtual clock (no binary).
autopilot_add_test(navigation_nodes_test
  SOURCES navigation_nodes_test.cpp
  LABELS unit
  DEPS autopilot::planning_node)
