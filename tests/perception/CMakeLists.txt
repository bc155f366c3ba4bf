autopilot_add_test(perception_ground_filter_test
  SOURCES ground_filter_test.cpp
  LABELS unit
  DEPS autopilot::perception)

# The test reads libtorch's thread count back, so it sees libtorch's headers too.
autopilot_add_test(perception_road_mask_test
  SOURCES road_mask_test.cpp
  LABELS unit
  DEPS autopilot::perception autopilot::dep_torch)

if(TARGET autopilot::perception_enet)
  # The ENet tests see the network's private headers (libtorch) through the internal target.
  autopilot_add_test(perception_enet_test
    SOURCES enet_test.cpp
    LABELS unit
    DEPS autopilot::perception_enet_internal)
  autopilot_add_test(perception_road_segmenter_test
    SOURCES road_segmenter_test.cpp
    LABELS unit
    DEPS autopilot::perception_enet_internal)
endif()
if(TARGET autopilot::perception_enet)
  autopilot_add_test(perception_segmentation_eval_test
    SOURCES segmentation_eval_test.cpp
    LABELS unit
    DEPS autopilot::perception_enet_internal)
endif()

autopilot_add_test(perception_camera_jpeg_test
  SOURCES camera_jpeg_test.cpp
  LABELS unit
  DEPS autopilot::perception autopilot::dep_opencv)

autopilot_add_test(perception_camera_model_test
  SOURCES camera_model_test.cpp
  LABELS unit
  DEPS autopilot::perception)

# The depth camera's pipeline on frames rendered by the simulator's depth camera.
autopilot_add_test(perception_depth_pipeline_test
  SOURCES depth_pipeline_test.cpp
  LABELS unit
  DEPS autopilot::perception autopilot::sim_world)

# RGB-D visual odometry on rendered campus sequences with known motion.
autopilot_add_test(perception_visual_odometry_test
  SOURCES visual_odometry_test.cpp
  LABELS unit
  DEPS autopilot::perception autopilot::sim_world autopilot::dep_opencv)
target_compile_definitions(perception_visual_odometry_test PRIVATE
  AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The road's edges (ground-truth labels and ENet on rendered frames) against the map's
# drivable-surface outline, and the match that localises across the way.
if(TARGET autopilot::perception_enet)
  autopilot_add_test(perception_road_edges_test
    SOURCES road_edges_test.cpp
    LABELS unit
    DEPS autopilot::perception autopilot::perception_enet autopilot::sim_world
         autopilot::mapping_route autopilot::estimation_robot)
  target_compile_definitions(perception_road_edges_test PRIVATE
    AUTOPILOT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
