autopilot_add_module(mapping
  SOURCES
    occupancy_window.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_octomap)
