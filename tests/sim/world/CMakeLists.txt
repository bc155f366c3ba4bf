autopilot_add_test(sim_world_test
  SOURCES world_test.cpp site_test.cpp site_init_test.cpp campus_world_test.cpp
  LABELS unit
  DEPS autopilot::sim_world ${GeographicLib_LIBRARIES})

# The shipped map's promised properties, read with libosmium directly (not through sim::World).
autopilot_add_test(sim_campus_map_test
  SOURCES campus_map_test.cpp
  LABELS unit
  DEPS autopilot::sim_world autopilot::dep_osmium ${GeographicLib_LIBRARIES})

# The robot's lidar odometry on scans rendered by sim::World, a person walking beside the car.
autopilot_add_test(sim_lidar_odometry_walker_test
  SOURCES lidar_odometry_walker_test.cpp
  LABELS unit
  DEPS autopilot::sim_world autopilot::estimation_robot ${GeographicLib_LIBRARIES})
