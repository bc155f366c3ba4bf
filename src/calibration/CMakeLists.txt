autopilot_add_module(calibration
  SOURCES
    sphere_fit.cpp
    camera_intrinsics.cpp
    camera_lidar.cpp
    calibration_file.cpp
    csv_table.cpp
    imu_calibration.cpp
    steering_calibration.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres autopilot::dep_opencv)
add_subdirectory(tools)
