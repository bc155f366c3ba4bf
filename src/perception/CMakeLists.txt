# PCL and libtorch live in separate files: together in one file they take ~35 s to compile.
autopilot_add_module(perception
  SOURCES
    camera_jpeg.cpp
    camera_model.cpp
    depth_obstacles.cpp
    ground_filter.cpp
    road_edges.cpp
    road_mask.cpp
    visual_odometry.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS autopilot::dep_pcl autopilot::dep_opencv autopilot::dep_torch)

# ENet road segmentation (module perception_enet).
add_subdirectory(enet)
