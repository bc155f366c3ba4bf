#pragma once
// The calibration tools behind `autopilot calibrate ...`: each reads its captures (images, CSV
// logs), runs a calibration core, prints a report to `out` and writes its TOML block (see
// calibration_file.hpp) to `out_path` (or to `out` when empty). Errors go to `err` with the
// reason; the return value is the process exit code (0 ok, 1 calibration rejected, 2 bad input).
// Thread-safety: plain functions; no shared state.

#include <array>
#include <ostream>
#include <string>
#include <vector>

#include "autopilot/calibration/calibration_file.hpp"
#include "autopilot/core/status.hpp"
#include "firmware/link_protocol.h"

namespace autopilot::calibration {

struct CameraToolArgs {
  std::vector<std::string> images;  // files, or folders whose .png/.jpg files are all taken
  int board_inner_cols = 9;
  int board_inner_rows = 6;
  double square_size_m = 0.025;
  double max_edge_width_px = 3.5;
  bool estimate_k3 = false;
  bool estimate_skew = false;
  std::string out_path;
};
int RunCameraCalibration(const CameraToolArgs& args, std::ostream& out, std::ostream& err);

// A folder of poses: pose_<n>.png (the board seen by the camera) and pose_<n>.csv (the lidar
// scan taken with it: columns angle_rad, range_m); the camera's intrinsics from a calibration
// file with a [camera] block.
struct CameraLidarToolArgs {
  std::string poses_dir;
  std::string camera_file;
  int board_inner_cols = 9;
  int board_inner_rows = 6;
  double square_size_m = 0.025;
  double min_angle_rad = -0.8;
  double max_angle_rad = 0.8;
  double min_range_m = 0.3;
  double max_range_m = 4.0;
  std::string out_path;
};
int RunCameraLidarCalibration(const CameraLidarToolArgs& args, std::ostream& out,
                              std::ostream& err);

// An IMU log as CSV: a time column and three gyro and three accel columns, by header name or
// 0-based index, with scales to SI (e.g. 1e-3 for ms, MPU9250 +-500 dps: 1/65.5 deg/s per LSB).
struct ImuToolArgs {
  std::string csv_path;
  std::string time_column = "0";
  double time_scale_s = 1.0;
  std::array<std::string, 3> gyro_columns = {"1", "2", "3"};
  double gyro_scale_radps = 1.0;  // per unit in the file
  std::array<std::string, 3> accel_columns = {"4", "5", "6"};
  double accel_scale_mps2 = 1.0;
  bool misalignment = false;  // the 9-parameter accelerometer model (needs >= 9 positions)
  double window_s = 2.0;
  double max_gyro_std_radps = 0.01;
  std::string out_path;
};
int RunImuCalibration(const ImuToolArgs& args, std::ostream& out, std::ostream& err);

struct MagToolArgs {
  std::string csv_path;
  std::array<std::string, 3> columns = {"0", "1", "2"};
  double scale_ut = 1.0;  // uT per unit in the file
  std::string out_path;
};
int RunMagCalibration(const MagToolArgs& args, std::ostream& out, std::ostream& err);

// A manoeuvre log as CSV with columns time_s, servo_goal_ticks, duty_permille, speed_mps,
// yaw_rate_radps (by name). With `link_port`, the fitted servo calibration is sent to the
// firmware (SetCalibration, stored in its EEPROM) and its acceptance checked on its telemetry.
struct SteeringToolArgs {
  std::string log_path;
  double wheelbase_m = 0.26;
  std::string out_path;
  std::string link_port;
  int link_baud = 500000;
  double link_timeout_s = 3.0;
};
int RunSteeringCalibration(const SteeringToolArgs& args, std::ostream& out, std::ostream& err);

// The firmware's calibration message for a steering correction.
link::SetCalibration SteeringCalibrationMessage(const SteeringCorrection& s);

// Whether the firmware took a SetCalibration: its telemetry after the frame (at least two
// telemetry periods later) shows no new rejected frame. `before`/`after` are rx_bad_frames.
core::Status CheckCalibrationAccepted(std::uint16_t rx_bad_frames_before,
                                      std::uint16_t rx_bad_frames_after);

}  // namespace autopilot::calibration
