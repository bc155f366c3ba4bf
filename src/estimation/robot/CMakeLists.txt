# The robot's state estimator (EKF on MRPT's CKalmanFilterCapable) and ICP lidar odometry. MRPT and GeographicLib stay
# private: the public header needs only Eigen and core.
autopilot_add_module(estimation_robot
  SOURCES
    robot_ekf.cpp robot_ekf_models.cpp robot_ekf_mrpt_filter.cpp robot_ekf_history.cpp
    robot_ekf_gnss.cpp robot_ekf_relative.cpp robot_ekf_map_mag.cpp robot_ekf_health.cpp
    lidar_odometry.cpp odom_frame.cpp map_matcher.cpp motor_speed.cpp
  PUBLIC_DEPS autopilot::core autopilot::estimation Eigen3::Eigen
  PRIVATE_DEPS mrpt::slam autopilot::dep_opencv ${GeographicLib_LIBRARIES})
target_include_directories(autopilot_estimation_robot SYSTEM PRIVATE ${GeographicLib_INCLUDE_DIRS})
# The map matcher's coarse search adds rows of the likelihood field into rows of sums: -O3 lets
# GCC vectorise those loops (-O2's cost model leaves them scalar).
set_source_files_properties(map_matcher.cpp PROPERTIES COMPILE_OPTIONS -O3)
