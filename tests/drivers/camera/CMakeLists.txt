# The camera's sources and pairing: a recorded folder of frames the simulator renders (with known
# obstacles) replayed into the depth pipeline; missing devices through the real V4L2 and OpenNI2.
autopilot_add_test(drivers_camera_test
  SOURCES camera_test.cpp
  LABELS unit
  DEPS autopilot::drivers_camera autopilot::perception autopilot::sim_world autopilot::dep_opencv)
