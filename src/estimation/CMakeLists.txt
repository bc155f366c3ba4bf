autopilot_add_module(estimation
  SOURCES icp_matcher.cpp scan_to_map.cpp lidar_slam.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS mrpt::slam Ceres::ceres)

add_subdirectory(landmarks)
add_subdirectory(carmen)
add_subdirectory(robot)
add_subdirectory(node)
