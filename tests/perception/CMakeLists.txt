autopilot_add_test(perception_ground_filter_test
  SOURCES ground_filter_test.cpp
  LABELS unit
  DEPS autopilot::perception)

# The test reads libtorch's thread count back, so it sees libtorch's headers too.
autopilot_add_test(perception_road_mask_test
  SOURCES road_mask_test.cpp
  LABELS unit
  DEPS autopilot::perception autopilot::dep_torch)
