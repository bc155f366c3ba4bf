# The simulated GNSS receiver's error model; its fixes go on the wire through drivers_nmea's
# encoder. GeographicLib (ENU <-> WGS84) stays private.
autopilot_add_module(sim_gnss
  SOURCES
    gnss_receiver_model.cpp
  PUBLIC_DEPS autopilot::core autopilot::drivers_nmea Eigen3::Eigen
  PRIVATE_DEPS ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_sim_gnss SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
