autopilot_add_module(calibration
  SOURCES sphere_fit.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen
  PRIVATE_DEPS Ceres::ceres)
