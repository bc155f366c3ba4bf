// `autopilot calibrate camera|camera-lidar|imu|mag|steering`: the calibration tools; each prints
// its figures and writes its TOML block (src/calibration/README.md).

#include <iostream>
#include <memory>
#include <string>

#include "autopilot/calibration/tools.hpp"
#include "autopilot/config/app_config.hpp"
#include "commands.hpp"
#include "data_paths.hpp"
#include "task_table.hpp"

namespace autopilot::app {

void AddCalibrateCommands(const CommandContext& ctx) {
  CLI::App* calibrate = ctx.app->add_subcommand(
      "calibrate", "Calibrate the camera, camera-lidar pair, IMU, magnetometer or steering");
  calibrate->require_subcommand(1);

  auto cam = std::make_shared<calibration::CameraToolArgs>();
  CLI::App* camera = calibrate->add_subcommand(
      "camera", "Camera intrinsics by Zhang's method from checkerboard images");
  camera->add_option("IMAGES", cam->images, "Image files or folders of them")->required();
  camera->add_option("--cols", cam->board_inner_cols, "Inner corners along a row");
  camera->add_option("--rows", cam->board_inner_rows, "Inner corners along a column");
  camera->add_option("--square-m", cam->square_size_m, "Side of a square, m");
  camera->add_option("--max-edge-px", cam->max_edge_width_px,
                     "Blur limit: widest accepted mean edge width, px");
  camera->add_flag("--k3", cam->estimate_k3, "Also estimate k3 (wide-angle lenses)");
  camera->add_flag("--skew", cam->estimate_skew, "Also estimate skew (Ceres refinement)");
  camera->add_option("--out", cam->out_path, "Write the [camera] block here (default: stdout)");
  OnRun(camera, ctx,
        [cam] { return calibration::RunCameraCalibration(*cam, std::cout, std::cerr); });

  auto cl = std::make_shared<calibration::CameraLidarToolArgs>();
  CLI::App* camera_lidar = calibrate->add_subcommand(
      "camera-lidar", "Camera-lidar extrinsics from checkerboard poses (Zhang-Pless, Ceres LM)");
  camera_lidar->add_option("--poses", cl->poses_dir, "Folder of pose_<n>.png + pose_<n>.csv scans")
      ->required()
      ->check(CLI::ExistingDirectory);
  camera_lidar->add_option("--camera", cl->camera_file, "Calibration file with the [camera] block")
      ->required()
      ->check(CLI::ExistingFile);
  camera_lidar->add_option("--cols", cl->board_inner_cols, "Inner corners along a row");
  camera_lidar->add_option("--rows", cl->board_inner_rows, "Inner corners along a column");
  camera_lidar->add_option("--square-m", cl->square_size_m, "Side of a square, m");
  camera_lidar->add_option("--min-angle-rad", cl->min_angle_rad, "Board window, lidar frame");
  camera_lidar->add_option("--max-angle-rad", cl->max_angle_rad, "Board window, lidar frame");
  camera_lidar->add_option("--min-range-m", cl->min_range_m, "Board window");
  camera_lidar->add_option("--max-range-m", cl->max_range_m, "Board window");
  camera_lidar->add_option("--out", cl->out_path, "Write the [camera_lidar] block here");
  OnRun(camera_lidar, ctx,
        [cl] { return calibration::RunCameraLidarCalibration(*cl, std::cout, std::cerr); });

  auto imu_args = std::make_shared<calibration::ImuToolArgs>();
  CLI::App* imu = calibrate->add_subcommand(
      "imu", "Gyro bias at rest and the accelerometer's 6-position calibration from a CSV log");
  imu->add_option("CSV", imu_args->csv_path, "IMU log")->required()->check(CLI::ExistingFile);
  imu->add_option("--time-col", imu_args->time_column, "Time column (name or 0-based index)");
  imu->add_option("--time-scale", imu_args->time_scale_s, "Seconds per time unit");
  imu->add_option("--gyro-cols", imu_args->gyro_columns, "Three gyro columns");
  imu->add_option("--gyro-scale", imu_args->gyro_scale_radps, "rad/s per gyro unit");
  imu->add_option("--accel-cols", imu_args->accel_columns, "Three accel columns");
  imu->add_option("--accel-scale", imu_args->accel_scale_mps2, "m/s^2 per accel unit");
  imu->add_flag("--misalignment", imu_args->misalignment,
                "9-parameter accelerometer model (>= 9 still positions)");
  imu->add_option("--window-s", imu_args->window_s, "Length of a still window, s");
  imu->add_option("--max-gyro-std", imu_args->max_gyro_std_radps,
                  "Stillness: largest per-axis gyro std, rad/s");
  imu->add_option("--out", imu_args->out_path, "Write the [imu] block here");
  OnRun(imu, ctx,
        [imu_args] { return calibration::RunImuCalibration(*imu_args, std::cout, std::cerr); });

  auto mag_args = std::make_shared<calibration::MagToolArgs>();
  CLI::App* mag = calibrate->add_subcommand(
      "mag", "Magnetometer hard/soft-iron ellipsoid fit (Ceres) from a CSV log");
  mag->add_option("CSV", mag_args->csv_path, "Magnetometer log")
      ->required()
      ->check(CLI::ExistingFile);
  mag->add_option("--cols", mag_args->columns, "Three columns (names or 0-based indices)");
  mag->add_option("--scale", mag_args->scale_ut, "uT per unit in the file");
  mag->add_option("--out", mag_args->out_path, "Write the [magnetometer] block here");
  OnRun(mag, ctx,
        [mag_args] { return calibration::RunMagCalibration(*mag_args, std::cout, std::cerr); });

  auto st = std::make_shared<calibration::SteeringToolArgs>();
  CLI::App* steering = calibrate->add_subcommand(
      "steering",
      "Servo ticks <-> steering angle and drive PWM <-> speed from a logged manoeuvre; "
      "optionally written to the firmware's EEPROM over the link");
  steering
      ->add_option("LOG", st->log_path,
                   "CSV: time_s, servo_goal_ticks, duty_permille, speed_mps, yaw_rate_radps")
      ->required()
      ->check(CLI::ExistingFile);
  auto vehicle_config =
      std::make_shared<std::string>(DataPath("config/robot.toml"));
  steering
      ->add_option("--config", *vehicle_config,
                   "The robot's config: its [vehicle] wheelbase_m (default config/robot.toml)")
      ->capture_default_str();
  auto* wheelbase = steering->add_option("--wheelbase-m", st->wheelbase_m,
                                         "Rear to front axle, m (not --config's)");
  steering->add_option("--out", st->out_path, "Write the [steering] block here");
  steering->add_option("--write-link", st->link_port,
                       "Send the servo calibration to the firmware on this serial port (stop "
                       "the autopilot first)");
  steering->add_option("--baud", st->link_baud, "Link baud rate");
  OnRun(steering, ctx, [st, vehicle_config, wheelbase] {
    if (wheelbase->count() == 0) {
      auto config = config::LoadAppConfig(*vehicle_config, TaskSpecs());
      if (!config.ok()) {
        std::cerr << config.status().ToString() << "\n";
        return 2;
      }
      st->wheelbase_m = config->vehicle.wheelbase_m;
    }
    return calibration::RunSteeringCalibration(*st, std::cout, std::cerr);
  });
}

}  // namespace autopilot::app
