autopilot_add_module(estimation
  SOURCES icp_matcher.cpp scan_to_map.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS mrpt::slam)

add_subdirectory(landmarks)
add_subdirectory(carmen)
add_subdirectory(robot)
add_subdirectory(node)
