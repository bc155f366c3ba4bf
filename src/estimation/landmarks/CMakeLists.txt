# Landmark EKF (thesis model) and its dataset evaluation. Plain Eigen, no MRPT: see README.md.
autopilot_add_module(estimation_landmarks
  SOURCES landmark_ekf.cpp landmark_eval.cpp
  PUBLIC_DEPS autopilot::core Eigen3::Eigen)
