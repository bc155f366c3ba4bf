#include "app_config.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "autopilot/calibration/calibration_file.hpp"
#include "autopilot/core/config.hpp"

namespace autopilot::app {

perception::PinholeCamera DepthCameraOf(const CameraConfig& camera) {
  perception::PinholeCamera c;
  const double k = camera.depth_width / 640.0;
  c.width = camera.depth_width;
  c.height = camera.depth_height;
  c.fx_px = c.fy_px = 570.0 * k;
  c.cx_px = 0.5 * (c.width - 1);
  c.cy_px = 0.5 * (c.height - 1);
  c.x_m = camera.mount_x_m;
  c.z_m = camera.mount_z_m;
  c.pitch_rad = camera.pitch_deg * M_PI / 180.0;
  return c;
}

namespace {

// The calibration tools' file: read strictly by its own reader; what the autopilot uses of it
// today is the magnetometer (the EKF's heading at rest).
core::Status ApplyCalibration(AppConfig* c) {
  auto file = core::ConfigFile::Load(c->calibration_path);
  if (!file.ok()) {
    return core::Status(file.status().code(),
                        c->path + ": calibration.file: " + file.status().message());
  }
  auto cal = calibration::ReadCalibrationFile(*file);
  if (!cal.ok()) return cal.status();
  if (const auto& m = cal->magnetometer) {
    EstimationConfig& est = c->estimation;
    for (int i = 0; i < 3; ++i) est.mag_hard_iron_ut[i] = m->hard_iron_ut[i];
    for (int i = 0; i < 9; ++i) est.mag_soft_iron[i] = m->soft_iron(i / 3, i % 3);
    if (m->field_strength_ut > 0.0) est.ekf.mag_expected_norm_ut = m->field_strength_ut;
    est.use_magnetometer = true;
    est.ekf.use_magnetometer = true;
    est.ekf.mag_initialises_heading = true;
  }
  return core::Status::Ok();
}

}  // namespace

core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table) {
  auto file = core::ConfigFile::Load(path);
  if (!file.ok()) return file.status();
  core::ConfigReader r(*file);
  AppConfig c;
  c.path = path;

  r.Read("telemetry.lcm_url", &c.sink.lcm_url);
  r.Read("telemetry.log_flush_period_s", &c.sink.log_flush_period_s, 0.01, 60.0);
  r.Read("telemetry.stats_period_s", &c.telemetry.stats_period_s, 0.1, 60.0);

  r.Read("drive_gate.command_timeout_s", &c.drive_gate.command_timeout_s, 0.001, 1.0);
  r.Read("drive_gate.safety_timeout_s", &c.drive_gate.safety_timeout_s, 0.001, 1.0);
  r.Read("drive_gate.max_speed_mps", &c.drive_gate.max_speed_mps, 0.01, 5.0);
  r.Read("drive_gate.max_steering_rad", &c.drive_gate.max_steering_rad, 0.01, 1.0);

  for (const core::TaskSpec& spec : table) {
    TaskOverride o{spec.priority, spec.cpu};
    const std::string prefix = "tasks." + spec.name + ".";
    r.Read(prefix + "priority", &o.priority, 0, 99);
    // A CPU this machine lacks is a scheduling warning at start, not a config error: the same
    // robot config is checked on developer machines with fewer cores.
    r.Read(prefix + "cpu", &o.cpu, -1, 63);
    c.tasks[spec.name] = o;
  }
  // Paths in the config are relative to the config file's folder.
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  const auto resolve = [&](const std::string& p) {
    return p.empty() || std::filesystem::path(p).is_absolute()
               ? p
               : (base / p).lexically_normal().string();
  };
  c.site_path = "../maps/campus/site.toml";
  r.Read("site.settings", &c.site_path);
  c.site_path = resolve(c.site_path);

  sim::SimulationOptions& so = c.sim;
  so.site_path = c.site_path;
  so.start_place = "Hale Library";
  r.Read("sim.start_place", &so.start_place);
  r.Read("camera.depth", &c.camera.depth);
  r.Read("camera.mount_x_m", &c.camera.mount_x_m, -2.0, 2.0);
  r.Read("camera.mount_z_m", &c.camera.mount_z_m, 0.01, 3.0);
  r.Read("camera.pitch_deg", &c.camera.pitch_deg, -30.0, 80.0);
  r.Read("camera.depth_width", &c.camera.depth_width, 16, 640);
  r.Read("camera.depth_height", &c.camera.depth_height, 12, 480);
  r.Read("camera.depth_rate_hz", &c.camera.depth_rate_hz, 0.1, 30.0);
  r.Read("camera.obstacle_memory_s", &c.camera.obstacle_memory_s, 0.1, 60.0);
  r.Read("camera.visual_odometry", &c.camera.visual_odometry);
  r.Read("camera.sim_brightness_min", &c.camera.sim_brightness_min, 0.05, 1.2);
  r.Read("camera.sim_pixel_noise", &c.camera.sim_pixel_noise, 0.0, 50.0);
  r.Read("camera.road_edges", &c.camera.road_edges);
  r.Read("camera.road_obstacles", &c.camera.road_obstacles);
  r.Read("camera.road_obstacle_max_range_m", &c.camera.road_obstacle_max_range_m, 1.0, 8.0);
  r.Read("camera.road_obstacle_min_confidence", &c.camera.road_obstacle_min_confidence, 0.5, 1.0);
  r.Read("camera.segmentation_interval_s", &c.camera.segmentation_interval_s, 0.05, 60.0);
  r.Read("camera.segmentation_threads", &c.camera.segmentation_threads, 1, 16);
  c.camera.segmentation_model = "../models/enet_road.pt";
  r.Read("camera.segmentation_model", &c.camera.segmentation_model);
  c.camera.segmentation_model = resolve(c.camera.segmentation_model);
  r.ReadChoice("camera.source", &c.camera.source, {"astra", "folder"});
  r.Read("camera.colour_device", &c.camera.colour_device);
  r.Read("camera.depth_uri", &c.camera.depth_uri);
  r.Read("camera.folder", &c.camera.folder);
  c.camera.folder = resolve(c.camera.folder);
  if (c.camera.source == "folder" && c.camera.folder.empty())
    r.AddError("camera.folder", "camera.source = \"folder\" needs the recording's folder");
  r.Read("camera.folder_loop", &c.camera.folder_loop);
  r.Read("camera.capture_width", &c.camera.capture_width, 16, 4096);
  r.Read("camera.capture_height", &c.camera.capture_height, 12, 4096);
  r.Read("camera.capture_rate_hz", &c.camera.capture_rate_hz, 1.0, 120.0);
  r.Read("sim.motor_gain_error", &so.motor_gain_error, 0.0, 0.3);
  r.Read("sim.gnss_rate_hz", &so.gnss_rate_hz, 1.0, 10.0);
  r.Read("sim.gnss_baud", &so.gnss_baud, 4800, 921600);
  r.Read("sim.gnss_horizontal_cep_m", &so.gnss.horizontal_cep_m, 0.01, 100.0);
  r.Read("sim.gnss_bias_time_constant_s", &so.gnss.bias_time_constant_s, 1.0, 7200.0);
  r.Read("sim.gnss_time_to_first_fix_s", &so.gnss.time_to_first_fix_s, 0.0, 3600.0);
  so.gnss.time_known_s = std::min(so.gnss.time_known_s, so.gnss.time_to_first_fix_s);
  r.Read("sim.lidar_scan_frequency_hz", &so.lidar.scan_frequency_hz, 5.0, 12.0);
  r.Read("sim.faults.lidar_silent_from_s", &so.faults.lidar_silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.lidar_silent_for_s", &so.faults.lidar_silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.lidar_garbage_bytes_per_s", &so.faults.lidar_garbage_bytes_per_s, 0.0, 1e5);
  r.Read("sim.faults.link_silent_from_s", &so.faults.link_silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.link_silent_for_s", &so.faults.link_silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.link_garbage_bytes_per_s", &so.faults.link_garbage_bytes_per_s, 0.0, 1e5);
  r.Read("sim.faults.imu_freeze_from_s", &so.mega.imu_freeze_from_s, -1.0, 1e7);
  r.Read("sim.faults.imu_freeze_for_s", &so.mega.imu_freeze_for_s, 0.0, 1e7);
  r.Read("sim.faults.battery_low_at_s", &so.mega.battery_low_at_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_silent_from_s", &so.gnss.faults.silent_from_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_silent_for_s", &so.gnss.faults.silent_for_s, 0.0, 1e7);
  r.Read("sim.faults.gnss_freeze_from_s", &so.gnss.faults.freeze_from_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_freeze_for_s", &so.gnss.faults.freeze_for_s, 0.0, 1e7);
  r.Read("sim.faults.gnss_jump_at_s", &so.gnss.faults.jump_at_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_jump_east_m", &so.gnss.faults.jump_east_m, -1e4, 1e4);
  r.Read("sim.faults.gnss_jump_north_m", &so.gnss.faults.jump_north_m, -1e4, 1e4);
  r.Read("sim.faults.gnss_jump_for_s", &so.gnss.faults.jump_for_s, -1.0, 1e7);
  r.Read("sim.faults.gnss_delay_s", &so.gnss.faults.delay_s, 0.0, 60.0);
  std::vector<std::string> script;
  r.Read("sim.script", &script);
  for (const std::string& line : script) {
    std::istringstream in(line);
    ScriptSegment seg;
    std::string extra;
    if (!(in >> seg.duration_s >> seg.speed_mps >> seg.steering_rad) || (in >> extra) ||
        !(seg.duration_s > 0) || std::abs(seg.speed_mps) > 5 || std::abs(seg.steering_rad) > 1) {
      r.AddError(
          "sim.script",
          "segment \"" + line +
              "\" must be \"duration_s speed_mps steering_rad\" (duration > 0, |speed| <= 5, "
              "|steering| <= 1)");
      continue;
    }
    c.script.push_back(seg);
  }

  r.Read("lidar.port", &c.lidar.port);
  r.Read("lidar.baud", &c.lidar.baud, 50, 4'000'000);
  r.Read("link.port", &c.link.port);
  r.Read("link.baud", &c.link.baud, 50, 4'000'000);
  r.ReadChoice("gnss.source", &c.gnss.kind, {"serial", "tcp", "udp"});
  r.Read("gnss.port", &c.gnss.port);
  r.Read("gnss.baud", &c.gnss.baud, 50, 4'000'000);
  r.Read("gnss.host", &c.gnss.host);
  r.Read("gnss.net_port", &c.gnss.net_port, 1, 65535);

  EstimationConfig& est = c.estimation;
  r.Read("sim.faults.lidar_odometry_delay_s", &est.lidar_odometry_delay_s, 0.0, 60.0);
  r.Read("estimation.use_magnetometer", &est.use_magnetometer);
  est.ekf.use_magnetometer = est.use_magnetometer;
  r.Read("estimation.mag_initialises_heading", &est.ekf.mag_initialises_heading);
  r.Read("estimation.mag_hard_iron_x_ut", &est.mag_hard_iron_ut[0], -1000.0, 1000.0);
  r.Read("estimation.mag_hard_iron_y_ut", &est.mag_hard_iron_ut[1], -1000.0, 1000.0);
  r.Read("estimation.mag_hard_iron_z_ut", &est.mag_hard_iron_ut[2], -1000.0, 1000.0);
  double declination_deg = est.ekf.mag_declination_rad * 180.0 / M_PI;
  double inclination_deg = est.ekf.mag_expected_inclination_rad * 180.0 / M_PI;
  r.Read("estimation.mag_declination_deg", &declination_deg, -180.0, 180.0);
  r.Read("estimation.mag_inclination_deg", &inclination_deg, -90.0, 90.0);
  est.ekf.mag_declination_rad = declination_deg * M_PI / 180.0;
  est.ekf.mag_expected_inclination_rad = inclination_deg * M_PI / 180.0;
  r.Read("estimation.mag_field_norm_ut", &est.ekf.mag_expected_norm_ut, 1.0, 1000.0);
  r.Read("estimation.gnss_antenna_x_m", &est.ekf.gnss_antenna_x_m, -5.0, 5.0);
  r.Read("estimation.gnss_antenna_y_m", &est.ekf.gnss_antenna_y_m, -5.0, 5.0);
  r.Read("estimation.gnss_min_satellites", &est.ekf.gnss_min_satellites, 0, 64);
  r.Read("estimation.gnss_max_hdop", &est.ekf.gnss_max_hdop, 0.1, 99.0);
  r.Read("estimation.map_in_use_s", &est.ekf.map_in_use_s, 0.1, 600.0);
  r.Read("estimation.gnss_bias_stddev_m", &est.ekf.gnss_bias_stddev_m, 0.0, 100.0);
  r.Read("estimation.gnss_bias_time_constant_s", &est.ekf.gnss_bias_time_constant_s, 1.0, 1e5);
  r.Read("estimation.gnss_residual_stddev_m", &est.ekf.gnss_residual_stddev_m, 0.0, 100.0);
  r.Read("estimation.gnss_velocity_stddev_mps", &est.ekf.gnss_velocity_stddev_mps, 0.01, 10.0);
  r.Read("estimation.max_delay_s", &est.ekf.max_delay_s, 0.1, 60.0);
  r.Read("estimation.relative_nis_window", &est.ekf.relative_nis_window, 0, 32);
  r.Read("estimation.zero_velocity_after_s", &est.zero_velocity_after_s, 0.1, 10.0);
  r.Read("estimation.motor_full_duty_speed_mps", &est.motor_full_duty_speed_mps, 0.01, 10.0);
  r.Read("estimation.motor_speed_stddev_mps", &est.motor_speed_stddev_mps, 0.0, 2.0);
  r.Read("estimation.motor_speed_stddev_fraction", &est.motor_speed_stddev_fraction, 0.0, 1.0);
  r.Read("estimation.motor_speed_settle_s", &est.motor_speed_settle_s, 0.0, 5.0);
  r.Read("estimation.motor_time_constant_s", &est.motor_time_constant_s, 0.0, 5.0);
  r.Read("estimation.motor_max_accel_mps2", &est.motor_max_accel_mps2, 0.01, 20.0);
  r.Read("estimation.map_match_interval_s", &est.map_match_interval_s, 0.0, 60.0);
  r.Read("estimation.zero_velocity_stddev_mps", &est.zero_velocity_stddev_mps, 0.001, 1.0);
  r.Read("estimation.heading_init_min_speed_mps", &est.ekf.heading_init_min_speed_mps, 0.05, 50.0);
  r.Read("estimation.heading_init_baseline_m", &est.ekf.heading_init_baseline_m, 0.1, 1000.0);

  NavigationConfig& nav = c.navigation;
  r.Read("navigation.mission_timeout_s", &nav.mission_timeout_s, 1.0, 1e5);
  r.Read("navigation.max_speed_mps", &nav.max_speed_mps, 0.05, 5.0);
  r.Read("navigation.arrival_tolerance_m", &nav.arrival_tolerance_m, 0.05, 5.0);
  r.Read("navigation.look_ahead_m", &nav.look_ahead_m, 1.0, 50.0);
  r.Read("navigation.costmap_window_m", &nav.costmap_window_m, 4.0, 100.0);
  r.Read("navigation.costmap_resolution_m", &nav.costmap_resolution_m, 0.02, 0.5);
  r.Read("navigation.lidar_x_m", &nav.lidar_x_m, -2.0, 2.0);
  c.estimation.lidar_x_m = nav.lidar_x_m;
  r.Read("navigation.blocked_confirm_s", &nav.blocked_confirm_s, 0.0, 60.0);
  r.Read("navigation.ir_guard_m", &nav.ir_guard_m, 0.0, 1.0);
  if (nav.ir_guard_m > 0.0 && nav.ir_guard_m <= 0.12) {
    r.AddError("navigation.ir_guard_m",
               "must be 0 (off) or beyond the firmware's 0.12 m IR stop, or it guards nothing");
  }
  r.Read("navigation.failsafe_timeout_s", &nav.failsafe_timeout_s, 0.1, 600.0);
  r.Read("navigation.max_reroutes", &nav.max_reroutes, 0, 100);
  r.Read("navigation.sim_pedestrians_yield", &nav.sim_pedestrians_yield);
  r.Read("navigation.sim_pedestrian_patience_s", &nav.sim_pedestrian_patience_s, 0.0, 600.0);
  r.Read("navigation.campaign_min_route_m", &nav.campaign_min_route_m, 1.0, 1e4);
  r.Read("navigation.campaign_max_route_m", &nav.campaign_max_route_m, 1.0, 1e4);
  r.Read("navigation.campaign_obstacles", &nav.campaign_obstacles, 0, 20);
  r.Read("navigation.campaign_obstacle_height_m", &nav.campaign_obstacle_height_m, 0.05, 3.0);
  r.Read("navigation.campaign_mission_timeout_s", &nav.campaign_mission_timeout_s, 1.0, 1e5);
  r.Read("navigation.campaign_gnss_outage_s", &nav.campaign_gnss_outage_s, 0.0, 60.0);
  if (nav.campaign_max_route_m < nav.campaign_min_route_m) {
    r.AddError("navigation.campaign_max_route_m", "must be >= navigation.campaign_min_route_m");
  }

  c.safety.required = {"SCAN", "IMU", "MEGA_STATE"};
  r.Read("safety.required", &c.safety.required);
  r.Read("safety.stale_after_periods", &c.safety.stale_after_periods, 1.5, 100.0);
  r.Read("safety.operator_key_file", &c.operator_key_file);
  c.operator_key_file = resolve(c.operator_key_file);
  safety::SupervisorOptions& sv = c.supervisor;
  sv.inputs = c.safety;
  r.Read("safety.auto_arm", &sv.auto_arm);
  bool check_ekf = true;
  r.Read("safety.check_ekf", &check_ekf);
  if (!check_ekf) {
    sv.ekf_unhealthy.action = safety::Action::kNone;
    sv.ekf_no_heading.action = safety::Action::kNone;
  }
  r.Read("safety.ekf_max_position_std_m", &sv.ekf_max_position_std_m, 0.01, 100.0);
  r.Read("safety.max_speed_mps", &sv.max_speed_mps, 0.01, 10.0);
  r.Read("safety.creep_speed_mps", &sv.creep_speed_mps, 0.01, 10.0);
  r.Read("safety.battery_low_v", &sv.battery_low_v, 0.1, 100.0);
  r.Read("safety.battery_critical_v", &sv.battery_critical_v, 0.1, 100.0);
  r.Read("safety.gnss_min_sats", &sv.gnss_min_sats, 0, 64);
  r.Read("safety.gnss_max_hdop", &sv.gnss_max_hdop, 0.1, 100.0);
  if (const core::Status s = sv.Validate(); !s.ok()) r.AddError("safety", s.message());
  r.Read("calibration.file", &c.calibration_path);
  c.calibration_path = resolve(c.calibration_path);
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  if (!c.calibration_path.empty()) AUTOPILOT_RETURN_IF_ERROR(ApplyCalibration(&c));
  return c;
}

}  // namespace autopilot::app
