# The RGB-D camera: V4L2 colour (OpenCV videoio), OpenNI2 depth, the recorded-folder source, and
# the camera that pairs and scales their frames. OpenCV and OpenNI2 stay inside these files.
autopilot_add_module(drivers_camera
  SOURCES folder_source.cpp openni2_depth_source.cpp rgbd_camera.cpp v4l2_colour_source.cpp
  PUBLIC_DEPS autopilot::core
  PRIVATE_DEPS autopilot::dep_opencv autopilot::dep_openni2)
