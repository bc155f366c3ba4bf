autopilot_add_module(planning
  SOURCES
    arc_check.cpp
    local_planner.cpp
    local_planner_ompl.cpp
    mission.cpp
    path_smoothing.cpp
  PUBLIC_DEPS autopilot::core autopilot::mapping Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_ompl autopilot::dep_opencv)
add_subdirectory(node)
