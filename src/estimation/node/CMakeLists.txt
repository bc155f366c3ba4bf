# The estimation rows (lidar_odometry, map_matching, ekf; visual_odometry and segmentation with a
# camera) behind their channels, and the trajectory metrics of their logs.
autopilot_add_module(estimation_node
  SOURCES
    estimation_graph.cpp
    graph_messages.cpp
    log_map.cpp
    site_matchers.cpp
    trajectory_metrics.cpp
  PUBLIC_DEPS autopilot::config autopilot::estimation_robot autopilot::estimation
              autopilot::mapping_route autopilot::perception autopilot::perception_enet
              autopilot::sim_world autopilot::msgs
  PRIVATE_DEPS autopilot::mapping)
target_link_libraries(autopilot_estimation_node PRIVATE ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_estimation_node SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
