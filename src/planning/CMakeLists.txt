autopilot_add_module(planning
  SOURCES geometric_planner.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_ompl)
