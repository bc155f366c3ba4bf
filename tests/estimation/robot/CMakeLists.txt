autopilot_add_test(estimation_robot_test
  SOURCES robot_ekf_test.cpp
  LABELS unit
  DEPS autopilot::estimation_robot)

autopilot_add_test(estimation_lidar_odometry_test
  SOURCES lidar_odometry_test.cpp
  LABELS unit
  DEPS autopilot::estimation_robot)

# A real MRPT rawlog (committed copy in tests/data/mrpt_sena) through ICP odometry and the EKF.
autopilot_add_test(estimation_rawlog_replay_test
  SOURCES rawlog_replay_test.cpp
  LABELS replay
  DEPS autopilot::estimation_robot mrpt::slam)

autopilot_add_test(estimation_odom_frame_test
  SOURCES odom_frame_test.cpp
  LABELS unit
  DEPS autopilot::estimation_robot)

autopilot_add_test(estimation_map_matcher_test
  SOURCES map_matcher_test.cpp
  LABELS unit
  DEPS autopilot::estimation_robot autopilot::mapping)

autopilot_add_test(estimation_motor_speed_test
  SOURCES motor_speed_test.cpp
  LABELS unit
  DEPS autopilot::estimation_robot)
