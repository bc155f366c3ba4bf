autopilot_add_test(mapping_local_costmap_test
  SOURCES local_costmap_test.cpp
  LABELS unit
  DEPS autopilot::mapping)

add_subdirectory(route)
