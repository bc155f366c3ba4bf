# One library per wire protocol / byte source; each is a pure parser or encoder core plus, where
# the robot needs it, a thin driver around it.
add_subdirectory(serial)
add_subdirectory(nmea)
add_subdirectory(ydlidar)
add_subdirectory(link)
add_subdirectory(camera)

# The driver rows through their channels, against the simulator's devices and a pty.
autopilot_add_test(driver_nodes_test
  SOURCES driver_nodes_test.cpp
  LABELS unit
  DEPS autopilot::drivers_node autopilot::sim autopilot::sim_mega autopilot::dep_opencv)

autopilot_add_test(lidar_pty_test
  SOURCES lidar_pty_test.cpp
  LABELS unit
  DEPS autopilot::drivers_node
  RUN_SERIAL)
