# The driver rows (lidar_driver, gnss_driver, mega_link, camera_driver) behind their channels, and
# the byte channels between them and their devices (ports, network, the simulator's devices).
autopilot_add_module(drivers_node
  SOURCES
    byte_io.cpp
    sensor_drivers.cpp
  PUBLIC_DEPS autopilot::config autopilot::drivers_link autopilot::drivers_nmea
              autopilot::drivers_ydlidar autopilot::drivers_serial autopilot::drivers_camera
              autopilot::perception autopilot::msgs
  PRIVATE_DEPS ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_drivers_node SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
