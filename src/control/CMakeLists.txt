autopilot_add_module(control
  SOURCES
    drive_behaviour.cpp
    drive_gate.cpp
    path_follower.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen)
add_subdirectory(node)
