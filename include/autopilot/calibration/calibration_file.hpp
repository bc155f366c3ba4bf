#pragma once
// The calibration file the calibration tools write (TOML, e.g. config/calibration.toml) and its
// strict reader. One block per calibration, scalar keys with units in their names; a tool
// writes only its own block, so blocks from several tools are concatenated into one file. They
// live in their own file, read with ReadCalibrationFile(); robot.toml names it (calibration.file)
// and the app applies its [magnetometer] block to the estimator.
//
// Blocks: [camera] (intrinsics), [camera_lidar] (camera_from_lidar), [imu] (gyro bias and/or
// accelerometer bias + transform), [magnetometer] (hard and soft iron), [steering] (servo
// calibration for the firmware's EEPROM and the drive PWM-speed fit).
// Thread-safety: pure functions.
// Edges: a block present with a key missing, an unknown or misspelt key, a wrong type or an
// out-of-range value fail with the key, the file and the line (core::ConfigReader).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>

#include "autopilot/calibration/camera_intrinsics.hpp"
#include "autopilot/core/config.hpp"
#include "autopilot/core/status.hpp"

namespace autopilot::calibration {

struct AccelCorrection {
  Eigen::Vector3d bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d transform = Eigen::Matrix3d::Identity();  // a = T (a_raw - bias)
};

struct MagCorrection {
  Eigen::Vector3d hard_iron_ut = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // m = A (m_raw - hard_iron)
  double field_strength_ut = 0.0;
};

// The steering servo's piecewise-linear map (the firmware's SetCalibration) and the drive fit.
struct SteeringCorrection {
  int servo_centre_ticks = 2048;
  int servo_left_ticks = 2348;     // at steering_left_mrad
  int servo_right_ticks = 1748;    // at steering_right_mrad
  int steering_left_mrad = 400;    // > 0
  int steering_right_mrad = -400;  // < 0
  // Steady speed = gain * (duty - deadband) beyond the deadband, forward and reverse.
  double forward_deadband_permille = 0.0;
  double forward_mps_per_permille = 0.0015;
  double reverse_deadband_permille = 0.0;  // <= 0
  double reverse_mps_per_permille = 0.0015;
};

struct CalibrationFile {
  std::optional<CameraIntrinsics> camera;
  std::optional<Eigen::Isometry3d> camera_from_lidar;
  std::optional<Eigen::Vector3d> gyro_bias_radps;
  std::optional<AccelCorrection> accel;
  std::optional<MagCorrection> magnetometer;
  std::optional<SteeringCorrection> steering;
};

// The TOML text of each block, with a leading comment line `comment` (e.g. source and figures).
std::string CameraBlock(const CameraIntrinsics& k, const std::string& comment);
std::string CameraLidarBlock(const Eigen::Isometry3d& camera_from_lidar,
                             const std::string& comment);
// Either part may be absent; at least one must be given.
std::string ImuBlock(const std::optional<Eigen::Vector3d>& gyro_bias_radps,
                     const std::optional<AccelCorrection>& accel, const std::string& comment);
std::string MagnetometerBlock(const MagCorrection& m, const std::string& comment);
std::string SteeringBlock(const SteeringCorrection& s, const std::string& comment);

// Reads every block present; every key of the file must belong to one.
core::StatusOr<CalibrationFile> ReadCalibrationFile(const core::ConfigFile& file);

}  // namespace autopilot::calibration
