autopilot_add_test(estimation_test
  SOURCES icp_matcher_test.cpp scan_to_map_test.cpp
  LABELS unit
  DEPS autopilot::estimation)

add_subdirectory(landmarks)
add_subdirectory(carmen)
add_subdirectory(robot)

# The estimation rows driven through their channels on a virtual clock (no binary).
autopilot_add_test(estimation_nodes_test
  SOURCES estimation_nodes_test.cpp
  LABELS unit
  DEPS autopilot::estimation_node)

autopilot_add_test(trajectory_metrics_test
  SOURCES trajectory_metrics_test.cpp
  LABELS unit
  DEPS autopilot::estimation_node)
