autopilot_add_test(mapping_local_costmap_test
  SOURCES local_costmap_test.cpp
  LABELS unit
  DEPS autopilot::mapping)

add_subdirectory(route)

autopilot_add_test(mapping_occupancy_grid_test
  SOURCES occupancy_grid_test.cpp
  LABELS unit
  DEPS autopilot::mapping autopilot::dep_opencv)

autopilot_add_test(mapping_map_picture_test
  SOURCES map_picture_test.cpp
  LABELS unit
  DEPS autopilot::mapping_route_tool autopilot::dep_opencv)
