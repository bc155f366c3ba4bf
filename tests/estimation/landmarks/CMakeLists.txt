autopilot_add_test(estimation_landmarks_test
  SOURCES landmark_ekf_test.cpp
  LABELS unit
  DEPS autopilot::estimation_landmarks)
