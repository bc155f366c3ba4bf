autopilot_add_module(mapping
  SOURCES
    local_costmap.cpp
    costmap_message.cpp
    occupancy_grid.cpp
  PUBLIC_DEPS autopilot::core autopilot::msgs Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_octomap autopilot::dep_opencv yaml-cpp)

# The OSM map and router.
add_subdirectory(route)
