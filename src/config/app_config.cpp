#include "autopilot/config/app_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string_view>
#include <utility>
#include <variant>

#include "autopilot/calibration/calibration_file.hpp"
#include "autopilot/core/config.hpp"

namespace autopilot::config {

double VehicleConfig::turning_radius_m() const { return wheelbase_m / std::tan(max_steering_rad); }

std::array<IrMount, 3> VehicleConfig::ir_mounts() const {
  return {{{ir_side_x_m, ir_side_y_m, ir_side_yaw_rad},
           {ir_centre_x_m, 0.0, 0.0},
           {ir_side_x_m, -ir_side_y_m, -ir_side_yaw_rad}}};
}

perception::PinholeCamera DepthCameraOf(const CameraConfig& camera, const VehicleConfig& vehicle) {
  perception::PinholeCamera c;
  const double k = camera.depth_width / 640.0;
  c.width = camera.depth_width;
  c.height = camera.depth_height;
  c.fx_px = c.fy_px = 570.0 * k;
  c.cx_px = 0.5 * (c.width - 1);
  c.cy_px = 0.5 * (c.height - 1);
  c.x_m = vehicle.camera_x_m;
  c.z_m = vehicle.camera_z_m;
  c.pitch_rad = vehicle.camera_pitch_deg * M_PI / 180.0;
  return c;
}

namespace {

// The declaration table: every key of the config once, with its unit, range (or choices), doc
// and the AppConfig field it fills; that field's initialiser is its default.
template <typename T>
using Field = T& (*)(AppConfig&);
// CONFIG_FIELD(vehicle.lidar_x_m): [](AppConfig& c) -> auto& { return c.vehicle.lidar_x_m; }
#define CONFIG_FIELD(member) \
  [](AppConfig & c) -> auto& { return c.member; }

struct Degrees {  // read in degrees, kept in radians
  Field<double> radians;
};
struct PerTask {  // tasks.<task>.<member> for each task of the table; defaults from the table
  int TaskOverride::*member;
};
struct Parsed {  // read and checked by its own code after the loop (a format of its own)
  const char* default_value;
};
using Binding = std::variant<Field<bool>, Field<int>, Field<double>, Field<std::string>,
                             Field<std::vector<std::string>>, Degrees, PerTask, Parsed>;

struct KeyDecl {
  const char* key;
  const char* unit;
  double min = 0.0;
  double max = 0.0;
  std::vector<std::string> choices;  // a string key takes only these
  Binding field;
  const char* doc;
};

KeyDecl Number(const char* key, const char* unit, double min, double max, Field<double> field,
               const char* doc) {
  return {key, unit, min, max, {}, field, doc};
}
KeyDecl Number(const char* key, const char* unit, int min, int max, Field<int> field,
               const char* doc) {
  return {key, unit, static_cast<double>(min), static_cast<double>(max), {}, field, doc};
}
KeyDecl Angle(const char* key, double min_deg, double max_deg, Field<double> radians,
              const char* doc) {
  return {key, "deg", min_deg, max_deg, {}, Degrees{radians}, doc};
}
KeyDecl Flag(const char* key, Field<bool> field, const char* doc) {
  return {key, "-", 0.0, 0.0, {}, field, doc};
}
KeyDecl Text(const char* key, Field<std::string> field, const char* doc) {
  return {key, "-", 0.0, 0.0, {}, field, doc};
}
KeyDecl Choice(const char* key, std::vector<std::string> choices, Field<std::string> field,
               const char* doc) {
  return {key, "-", 0.0, 0.0, std::move(choices), field, doc};
}
KeyDecl List(const char* key, Field<std::vector<std::string>> field, const char* doc) {
  return {key, "-", 0.0, 0.0, {}, field, doc};
}

const std::vector<KeyDecl>& Declarations() {
  static const std::vector<KeyDecl> keys = {
      Text("telemetry.lcm_url", CONFIG_FIELD(sink.lcm_url),
           "LCM provider of the live telemetry (ttl=0: this host only); \"\" = no network output"),
      Number("telemetry.log_flush_period_s", "s", 0.01, 60.0, CONFIG_FIELD(sink.log_flush_period_s),
             "--log is flushed at least this often"),
      Number("telemetry.stats_period_s", "s", 0.1, 60.0, CONFIG_FIELD(telemetry.stats_period_s),
             "period of RUNTIME_STATS"),

      Number("drive_gate.command_timeout_s", "s", 0.001, 1.0,
             CONFIG_FIELD(drive_gate.command_timeout_s),
             "a control command older than this: the gate drives zero"),
      Number("drive_gate.safety_timeout_s", "s", 0.001, 1.0,
             CONFIG_FIELD(drive_gate.safety_timeout_s),
             "a safety verdict older than this: the gate drives zero"),
      Number("drive_gate.max_speed_mps", "m/s", 0.01, 5.0, CONFIG_FIELD(drive_gate.max_speed_mps),
             "commands are clamped to +- this"),
      Number("drive_gate.max_steering_rad", "rad", 0.01, 1.0,
             CONFIG_FIELD(drive_gate.max_steering_rad), "commands are clamped to +- this"),

      {"tasks.<task>.priority",
       "-",
       0,
       99,
       {},
       PerTask{&TaskOverride::priority},
       "SCHED_FIFO priority on the robot; on the virtual clock only the order of ties"},
      // A CPU this machine lacks is a scheduling warning at start, not a config error: the same
      // robot config is checked on developer machines with fewer cores.
      {"tasks.<task>.cpu",
       "-",
       -1,
       63,
       {},
       PerTask{&TaskOverride::cpu},
       "the CPU the task is pinned to, -1 = any"},

      Number("vehicle.wheelbase_m", "m", 0.1, 2.0, CONFIG_FIELD(vehicle.wheelbase_m),
             "rear to front axle"),
      Number("vehicle.length_m", "m", 0.05, 3.0, CONFIG_FIELD(vehicle.length_m),
             "the footprint's length (a rectangle)"),
      Number("vehicle.width_m", "m", 0.05, 3.0, CONFIG_FIELD(vehicle.width_m),
             "the footprint's width"),
      Number("vehicle.rear_overhang_m", "m", 0.0, 3.0, CONFIG_FIELD(vehicle.rear_overhang_m),
             "the footprint behind the rear axle, < length_m"),
      Number("vehicle.max_steering_rad", "rad", 0.05, 1.2, CONFIG_FIELD(vehicle.max_steering_rad),
             "the front wheels' angle limit (the tightest turn: wheelbase / tan of it)"),
      Number("vehicle.steering_rate_radps", "rad/s", 0.1, 50.0,
             CONFIG_FIELD(vehicle.steering_rate_radps), "the steering servo's slew at the wheels"),
      Number("vehicle.max_speed_mps", "m/s", 0.1, 10.0, CONFIG_FIELD(vehicle.max_speed_mps),
             "the drive's top speed"),
      Number("vehicle.lidar_x_m", "m", -2.0, 2.0, CONFIG_FIELD(vehicle.lidar_x_m),
             "the lidar's centre ahead of the rear axle"),
      Number("vehicle.camera_x_m", "m", -2.0, 2.0, CONFIG_FIELD(vehicle.camera_x_m),
             "the camera ahead of the rear axle"),
      Number("vehicle.camera_z_m", "m", 0.01, 3.0, CONFIG_FIELD(vehicle.camera_z_m),
             "the camera above the ground"),
      Number("vehicle.camera_pitch_deg", "deg", -30.0, 80.0, CONFIG_FIELD(vehicle.camera_pitch_deg),
             "the camera looking down"),
      Number("vehicle.gnss_antenna_x_m", "m", -5.0, 5.0, CONFIG_FIELD(vehicle.gnss_antenna_x_m),
             "the GNSS antenna ahead of the rear axle (the EKF's lever arm)"),
      Number("vehicle.gnss_antenna_y_m", "m", -5.0, 5.0, CONFIG_FIELD(vehicle.gnss_antenna_y_m),
             "the GNSS antenna left of the centreline"),
      Number("vehicle.gnss_antenna_z_m", "m", 0.0, 3.0, CONFIG_FIELD(vehicle.gnss_antenna_z_m),
             "the GNSS antenna above the ground"),
      Number("vehicle.ir_centre_x_m", "m", -2.0, 2.0, CONFIG_FIELD(vehicle.ir_centre_x_m),
             "the centre IR ranger ahead of the rear axle, looking forward"),
      Number("vehicle.ir_side_x_m", "m", -2.0, 2.0, CONFIG_FIELD(vehicle.ir_side_x_m),
             "the left and right IR rangers ahead of the rear axle"),
      Number("vehicle.ir_side_y_m", "m", 0.0, 1.5, CONFIG_FIELD(vehicle.ir_side_y_m),
             "the left IR ranger left of the centreline (the right one mirrored)"),
      Number("vehicle.ir_side_yaw_rad", "rad", 0.0, 1.6, CONFIG_FIELD(vehicle.ir_side_yaw_rad),
             "the left IR ranger's axis turned left of forward (the right one mirrored)"),
      Number("vehicle.ir_z_m", "m", 0.0, 1.0, CONFIG_FIELD(vehicle.ir_z_m),
             "the IR rangers above the ground"),

      Text("site.settings", CONFIG_FIELD(site_path),
           "the site's settings (map, ENU origin, way widths, route profile), relative to this "
           "file"),

      Text("lidar.port", CONFIG_FIELD(lidar.port), "the YDLIDAR X4's serial device"),
      Number("lidar.baud", "baud", 50, 4'000'000, CONFIG_FIELD(lidar.baud), "its baud rate"),
      Text("link.port", CONFIG_FIELD(link.port), "the Arduino Mega's serial device"),
      Number("link.baud", "baud", 50, 4'000'000, CONFIG_FIELD(link.baud), "its baud rate"),
      Choice("gnss.source", {"serial", "tcp", "udp"}, CONFIG_FIELD(gnss.kind),
             "where the NMEA comes from: the receiver's port, a phone over TCP, or UDP"),
      Text("gnss.port", CONFIG_FIELD(gnss.port), "the receiver's serial device (source serial)"),
      Number("gnss.baud", "baud", 50, 4'000'000, CONFIG_FIELD(gnss.baud), "its baud rate"),
      Text("gnss.host", CONFIG_FIELD(gnss.host), "the NMEA server (source tcp)"),
      Number("gnss.net_port", "-", 1, 65535, CONFIG_FIELD(gnss.net_port),
             "the NMEA server's or the UDP listener's port (source tcp or udp)"),

      Flag("camera.depth", CONFIG_FIELD(camera.depth),
           "depth obstacles into the costmap (the simulator renders the Astra's frames)"),
      Number("camera.depth_width", "px", 16, 640, CONFIG_FIELD(camera.depth_width),
             "the depth frame's width (the Astra's 640x480 binned)"),
      Number("camera.depth_height", "px", 12, 480, CONFIG_FIELD(camera.depth_height),
             "the depth frame's height"),
      Number("camera.depth_rate_hz", "Hz", 0.1, 30.0, CONFIG_FIELD(camera.depth_rate_hz),
             "frames at most this often (the simulator renders one each 1 / this)"),
      Number("camera.obstacle_memory_s", "s", 0.1, 60.0, CONFIG_FIELD(camera.obstacle_memory_s),
             "camera obstacle points stay in the costmap this long"),
      Flag("camera.visual_odometry", CONFIG_FIELD(camera.visual_odometry),
           "RGB-D visual odometry on the registered colour frames, fused by the EKF (needs depth)"),
      Flag("camera.road_edges", CONFIG_FIELD(camera.road_edges),
           "ENet's road edges matched to the map's drivable outline localise across the way"),
      Flag("camera.road_obstacles", CONFIG_FIELD(camera.road_obstacles),
           "ENet's not-road boundary into the costmap as obstacle points"),
      Number("camera.road_obstacle_max_range_m", "m", 1.0, 8.0,
             CONFIG_FIELD(camera.road_obstacle_max_range_m), "not-road boundary points up to this"),
      Number("camera.road_obstacle_min_confidence", "-", 0.5, 1.0,
             CONFIG_FIELD(camera.road_obstacle_min_confidence),
             "least not-road probability of a boundary point"),
      Number("camera.segmentation_interval_s", "s", 0.05, 60.0,
             CONFIG_FIELD(camera.segmentation_interval_s), "at most one segmentation this often"),
      Number("camera.segmentation_threads", "-", 1, 16, CONFIG_FIELD(camera.segmentation_threads),
             "libtorch intra-op threads; more only where cores are spare (OpenMP workers spin)"),
      Text("camera.segmentation_model", CONFIG_FIELD(camera.segmentation_model),
           "the ENet weights, relative to this file"),
      Choice("camera.source", {"astra", "folder"}, CONFIG_FIELD(camera.source),
             "the robot's camera: the Astra (V4L2 colour, OpenNI2 depth) or a recording"),
      Text("camera.colour_device", CONFIG_FIELD(camera.colour_device),
           "the Astra's V4L2 colour node; \"\" = depth only"),
      Text("camera.depth_uri", CONFIG_FIELD(camera.depth_uri),
           "OpenNI2 device URI or an .oni recording; \"\" = the first device"),
      Text("camera.folder", CONFIG_FIELD(camera.folder),
           "the recording (frames.csv, PNGs) of source folder, relative to this file"),
      Flag("camera.folder_loop", CONFIG_FIELD(camera.folder_loop),
           "replay the folder again at its end"),
      Number("camera.capture_width", "px", 16, 4096, CONFIG_FIELD(camera.capture_width),
             "the devices' mode (scaled to depth_width x depth_height)"),
      Number("camera.capture_height", "px", 12, 4096, CONFIG_FIELD(camera.capture_height),
             "the devices' mode"),
      Number("camera.capture_rate_hz", "Hz", 1.0, 120.0, CONFIG_FIELD(camera.capture_rate_hz),
             "the devices' frame rate"),

      Flag("estimation.use_magnetometer", CONFIG_FIELD(estimation.use_magnetometer),
           "fuse the magnetometer's heading"),
      Flag("estimation.mag_initialises_heading",
           CONFIG_FIELD(estimation.ekf.mag_initialises_heading),
           "a magnetometer reading sets the heading at rest (calibrated); false: the GNSS course"),
      Number("estimation.mag_hard_iron_x_ut", "uT", -1000.0, 1000.0,
             CONFIG_FIELD(estimation.mag_hard_iron_ut[0]),
             "hard iron subtracted from the raw field, base_link x"),
      Number("estimation.mag_hard_iron_y_ut", "uT", -1000.0, 1000.0,
             CONFIG_FIELD(estimation.mag_hard_iron_ut[1]), "hard iron, base_link y"),
      Number("estimation.mag_hard_iron_z_ut", "uT", -1000.0, 1000.0,
             CONFIG_FIELD(estimation.mag_hard_iron_ut[2]), "hard iron, base_link z"),
      Angle("estimation.mag_declination_deg", -180.0, 180.0,
            CONFIG_FIELD(estimation.ekf.mag_declination_rad),
            "the site's declination (WMM), east positive"),
      Angle("estimation.mag_inclination_deg", -90.0, 90.0,
            CONFIG_FIELD(estimation.ekf.mag_expected_inclination_rad),
            "the site's inclination (WMM), downward positive"),
      Number("estimation.mag_field_norm_ut", "uT", 1.0, 1000.0,
             CONFIG_FIELD(estimation.ekf.mag_expected_norm_ut), "the site's field strength (WMM)"),
      Number("estimation.gnss_min_satellites", "-", 0, 64,
             CONFIG_FIELD(estimation.ekf.gnss_min_satellites),
             "a fix with fewer fails the EKF's quality gate"),
      Number("estimation.gnss_max_hdop", "-", 0.1, 99.0, CONFIG_FIELD(estimation.ekf.gnss_max_hdop),
             "a fix with a larger HDOP fails the quality gate"),
      Number("estimation.map_in_use_s", "s", 0.1, 600.0, CONFIG_FIELD(estimation.ekf.map_in_use_s),
             "GNSS jumps are not re-accepted this long after an accepted map match"),
      Number("estimation.gnss_bias_stddev_m", "m", 0.0, 100.0,
             CONFIG_FIELD(estimation.ekf.gnss_bias_stddev_m),
             "the receiver's wandering bias, stationary standard deviation; 0 = no bias state"),
      Number("estimation.gnss_bias_time_constant_s", "s", 1.0, 1e5,
             CONFIG_FIELD(estimation.ekf.gnss_bias_time_constant_s),
             "the bias's Gauss-Markov time constant"),
      Number("estimation.gnss_residual_stddev_m", "m", 0.0, 100.0,
             CONFIG_FIELD(estimation.ekf.gnss_residual_stddev_m),
             "least noise of a fix over the bias (multipath is not white); 0 = no floor"),
      Number("estimation.gnss_velocity_stddev_mps", "m/s", 0.01, 10.0,
             CONFIG_FIELD(estimation.ekf.gnss_velocity_stddev_mps), "GNSS velocity noise per axis"),
      Number("estimation.max_delay_s", "s", 0.1, 60.0, CONFIG_FIELD(estimation.ekf.max_delay_s),
             "history for late measurements; older ones are dropped"),
      Number("estimation.relative_nis_window", "-", 0, 32,
             CONFIG_FIELD(estimation.ekf.relative_nis_window),
             "odometry samples whose mean NIS scales their covariance; 0 = off"),
      Number("estimation.zero_velocity_after_s", "s", 0.1, 10.0,
             CONFIG_FIELD(estimation.zero_velocity_after_s),
             "the motor without duty this long: the car stands (zero-velocity update)"),
      Number("estimation.motor_full_duty_speed_mps", "m/s", 0.01, 10.0,
             CONFIG_FIELD(estimation.motor_full_duty_speed_mps),
             "the speed at full duty (the drive-speed calibration's)"),
      Number("estimation.motor_speed_stddev_mps", "m/s", 0.0, 2.0,
             CONFIG_FIELD(estimation.motor_speed_stddev_mps),
             "noise of the speed from the duty, fixed part; 0 = not fused"),
      Number("estimation.motor_speed_stddev_fraction", "-", 0.0, 1.0,
             CONFIG_FIELD(estimation.motor_speed_stddev_fraction),
             "noise of the speed from the duty, fraction of |speed|"),
      Number("estimation.motor_speed_settle_s", "s", 0.0, 5.0,
             CONFIG_FIELD(estimation.motor_speed_settle_s),
             "the duty steady this long before its speed is fused (the motor's lag)"),
      Number("estimation.motor_time_constant_s", "s", 0.0, 5.0,
             CONFIG_FIELD(estimation.motor_time_constant_s),
             "the motor as a first-order lag: speed through changes of duty too; 0 = off"),
      Number("estimation.motor_max_accel_mps2", "m/s^2", 0.01, 20.0,
             CONFIG_FIELD(estimation.motor_max_accel_mps2), "the lag model's acceleration cap"),
      Number("estimation.map_match_interval_s", "s", 0.0, 60.0,
             CONFIG_FIELD(estimation.map_match_interval_s),
             "a scan against the site map's walls this often, fused as a pose; 0 = off"),
      Number("estimation.zero_velocity_stddev_mps", "m/s", 0.001, 1.0,
             CONFIG_FIELD(estimation.zero_velocity_stddev_mps),
             "the standing speed's standard deviation"),
      Number("estimation.heading_init_min_speed_mps", "m/s", 0.05, 50.0,
             CONFIG_FIELD(estimation.ekf.heading_init_min_speed_mps),
             "the GNSS course sets the heading above this speed ..."),
      Number("estimation.heading_init_baseline_m", "m", 0.1, 1000.0,
             CONFIG_FIELD(estimation.ekf.heading_init_baseline_m), "... after this much driving"),

      Number("navigation.mission_timeout_s", "s", 1.0, 1e5,
             CONFIG_FIELD(navigation.mission_timeout_s), "a mission not arrived by then fails"),
      Number("navigation.max_speed_mps", "m/s", 0.05, 5.0, CONFIG_FIELD(navigation.max_speed_mps),
             "the path follower's cruise speed"),
      Number("navigation.arrival_tolerance_m", "m", 0.05, 5.0,
             CONFIG_FIELD(navigation.arrival_tolerance_m),
             "stopped with the estimate this close to the route's end: arrived"),
      Number("navigation.look_ahead_m", "m", 1.0, 50.0, CONFIG_FIELD(navigation.look_ahead_m),
             "the local planner's horizon"),
      Number("navigation.costmap_window_m", "m", 4.0, 100.0,
             CONFIG_FIELD(navigation.costmap_window_m), "the local costmap's edge"),
      Number("navigation.costmap_resolution_m", "m", 0.02, 0.5,
             CONFIG_FIELD(navigation.costmap_resolution_m), "the local costmap's cell"),
      Number("navigation.blocked_confirm_s", "s", 0.0, 60.0,
             CONFIG_FIELD(navigation.blocked_confirm_s),
             "blocked this long (not a passing pedestrian): re-route"),
      Number("navigation.ir_guard_m", "m", 0.0, 1.0, CONFIG_FIELD(navigation.ir_guard_m),
             "no forward while an IR ranger reads nearer; 0 = off, else > the firmware's 0.12"),
      Number("navigation.failsafe_timeout_s", "s", 0.1, 600.0,
             CONFIG_FIELD(navigation.failsafe_timeout_s),
             "safety refusing to drive this long fails the mission"),
      Number("navigation.max_reroutes", "-", 0, 100, CONFIG_FIELD(navigation.max_reroutes),
             "re-routes before a blocked mission fails"),
      Number("navigation.start_pose_after_s", "s", 0.0, 600.0,
             CONFIG_FIELD(navigation.start_pose_after_s),
             "no converged position this long after start: the known start place is the EKF's"),
      Number("navigation.start_pose_stddev_m", "m", 0.1, 100.0,
             CONFIG_FIELD(navigation.start_pose_stddev_m),
             "the start place's position uncertainty, per axis"),
      Number("navigation.no_progress_s", "s", 0.0, 600.0, CONFIG_FIELD(navigation.no_progress_s),
             "driving with no route progress (0.5 m) this long: re-route; 0 = off"),
      Number("navigation.route_wall_clearance_m", "m", 0.0, 5.0,
             CONFIG_FIELD(navigation.route_wall_clearance_m),
             "the route kept this far off the map's building walls; 0 = the ways as drawn"),

      List("safety.required", CONFIG_FIELD(safety.required),
           "the inputs (channels) that must be fresh and valid to drive"),
      Number("safety.stale_after_periods", "-", 1.5, 100.0,
             CONFIG_FIELD(safety.stale_after_periods),
             "an input older than this many of its nominal periods is stale"),
      Text("safety.operator_key_file", CONFIG_FIELD(operator_key_file),
           "hex HMAC-SHA256 key of operator commands, relative to this file; \"\" = none accepted"),
      Flag("safety.auto_arm", CONFIG_FIELD(supervisor.auto_arm),
           "arm once ready without the operator's authenticated arm"),
      Flag("safety.check_ekf", CONFIG_FIELD(check_ekf),
           "arming waits for a converged estimate and a known heading"),
      Number("safety.ekf_max_position_std_m", "m", 0.01, 100.0,
             CONFIG_FIELD(supervisor.ekf_max_position_std_m),
             "a larger position standard deviation: EKF unhealthy (WAIT)"),
      Number("safety.max_speed_mps", "m/s", 0.01, 10.0, CONFIG_FIELD(supervisor.max_speed_mps),
             "the speed limit without a restricting fault"),
      Number("safety.creep_speed_mps", "m/s", 0.01, 10.0, CONFIG_FIELD(supervisor.creep_speed_mps),
             "the speed limit under CREEP (e.g. no usable GNSS fix)"),
      Number("safety.battery_low_v", "V", 0.1, 100.0, CONFIG_FIELD(supervisor.battery_low_v),
             "the main pack below this: battery low"),
      Number("safety.battery_critical_v", "V", 0.1, 100.0,
             CONFIG_FIELD(supervisor.battery_critical_v),
             "the main pack below this: battery critical"),
      Number("safety.gnss_min_sats", "-", 0, 64, CONFIG_FIELD(supervisor.gnss_min_sats),
             "fewer satellites: no usable fix"),
      Number("safety.gnss_max_hdop", "-", 0.1, 100.0, CONFIG_FIELD(supervisor.gnss_max_hdop),
             "a larger HDOP: no usable fix"),

      Text("calibration.file", CONFIG_FIELD(calibration_path),
           "the calibration tools' file, relative to this file; its [magnetometer] replaces "
           "estimation.mag_*; \"\" = none"),

      Text("sim.start_place", CONFIG_FIELD(sim.start_place),
           "start on the road nearest this named place's entrance"),
      Number("sim.motor_gain_error", "-", 0.0, 0.3, CONFIG_FIELD(sim.motor_gain_error),
             "the motor's speed per commanded speed is drawn per run from 1 +- this"),
      Number("sim.gnss_rate_hz", "Hz", 1.0, 10.0, CONFIG_FIELD(sim.gnss_rate_hz),
             "the receiver's fix rate"),
      Number("sim.gnss_baud", "baud", 4800, 921600, CONFIG_FIELD(sim.gnss_baud),
             "the receiver's UART"),
      Number("sim.gnss_horizontal_cep_m", "m", 0.01, 100.0, CONFIG_FIELD(sim.gnss.horizontal_cep_m),
             "the receiver's CEP: a wandering bias (Gauss-Markov) plus white noise"),
      Number("sim.gnss_bias_time_constant_s", "s", 1.0, 7200.0,
             CONFIG_FIELD(sim.gnss.bias_time_constant_s), "the bias's time constant"),
      Number("sim.gnss_time_to_first_fix_s", "s", 0.0, 3600.0,
             CONFIG_FIELD(sim.gnss.time_to_first_fix_s),
             "no fix before this (hot start ~1, warm ~3, cold ~26)"),
      Number("sim.lidar_scan_frequency_hz", "Hz", 5.0, 12.0,
             CONFIG_FIELD(sim.lidar.scan_frequency_hz), "the X4's head turns this often"),
      {"sim.script",
       "-",
       0.0,
       0.0,
       {},
       Parsed{"[]"},
       "the test command without a goal: \"duration_s speed_mps steering_rad\" held in turn"},
      Flag("sim.pedestrians_yield", CONFIG_FIELD(navigation.sim_pedestrians_yield),
           "with a goal, pedestrians give way to the robot"),
      Number("sim.pedestrian_patience_s", "s", 0.0, 600.0,
             CONFIG_FIELD(navigation.sim_pedestrian_patience_s),
             "one kept waiting this long walks around the robot"),
      Number("sim.camera_brightness_min", "-", 0.05, 1.2, CONFIG_FIELD(camera.sim_brightness_min),
             "the scene's light is drawn per run from [this, 1.2]"),
      Number("sim.camera_pixel_noise_dn", "DN", 0.0, 50.0, CONFIG_FIELD(camera.sim_pixel_noise),
             "Gaussian noise of each rendered pixel"),

      Number("sim.faults.lidar_silent_from_s", "s", -1.0, 1e7,
             CONFIG_FIELD(sim.faults.lidar_silent_from_s),
             "the lidar sends nothing from then (< 0 = never) ..."),
      Number("sim.faults.lidar_silent_for_s", "s", 0.0, 1e7,
             CONFIG_FIELD(sim.faults.lidar_silent_for_s), "... for this long"),
      Number("sim.faults.lidar_garbage_bytes_per_s", "B/s", 0.0, 1e5,
             CONFIG_FIELD(sim.faults.lidar_garbage_bytes_per_s),
             "random bytes mixed into the lidar's stream"),
      Number("sim.faults.link_silent_from_s", "s", -1.0, 1e7,
             CONFIG_FIELD(sim.faults.link_silent_from_s),
             "the Mega's telemetry stops then (< 0 = never) ..."),
      Number("sim.faults.link_silent_for_s", "s", 0.0, 1e7,
             CONFIG_FIELD(sim.faults.link_silent_for_s), "... for this long"),
      Number("sim.faults.link_garbage_bytes_per_s", "B/s", 0.0, 1e5,
             CONFIG_FIELD(sim.faults.link_garbage_bytes_per_s),
             "random bytes mixed into the link's stream"),
      Number("sim.faults.imu_freeze_from_s", "s", -1.0, 1e7,
             CONFIG_FIELD(sim.mega.imu_freeze_from_s),
             "the IMU repeats its last counts from then (< 0 = never) ..."),
      Number("sim.faults.imu_freeze_for_s", "s", 0.0, 1e7, CONFIG_FIELD(sim.mega.imu_freeze_for_s),
             "... for this long"),
      Number("sim.faults.battery_low_at_s", "s", -1.0, 1e7, CONFIG_FIELD(sim.mega.battery_low_at_s),
             "the main pack reads 21.3 V from then on (< 0 = never)"),
      Number("sim.faults.gnss_silent_from_s", "s", -1.0, 1e7,
             CONFIG_FIELD(sim.gnss.faults.silent_from_s),
             "the receiver sends nothing from then (< 0 = never) ..."),
      Number("sim.faults.gnss_silent_for_s", "s", 0.0, 1e7,
             CONFIG_FIELD(sim.gnss.faults.silent_for_s), "... for this long"),
      Number("sim.faults.gnss_freeze_from_s", "s", -1.0, 1e7,
             CONFIG_FIELD(sim.gnss.faults.freeze_from_s),
             "every epoch repeats the last from then (< 0 = never) ..."),
      Number("sim.faults.gnss_freeze_for_s", "s", 0.0, 1e7,
             CONFIG_FIELD(sim.gnss.faults.freeze_for_s), "... for this long"),
      Number("sim.faults.gnss_jump_at_s", "s", -1.0, 1e7, CONFIG_FIELD(sim.gnss.faults.jump_at_s),
             "the reported position jumps then (< 0 = never) ..."),
      Number("sim.faults.gnss_jump_east_m", "m", -1e4, 1e4,
             CONFIG_FIELD(sim.gnss.faults.jump_east_m), "... by this east ..."),
      Number("sim.faults.gnss_jump_north_m", "m", -1e4, 1e4,
             CONFIG_FIELD(sim.gnss.faults.jump_north_m), "... and this north ..."),
      Number("sim.faults.gnss_jump_for_s", "s", -1.0, 1e7, CONFIG_FIELD(sim.gnss.faults.jump_for_s),
             "... for this long (<= 0: the rest of the run)"),
      Number("sim.faults.gnss_delay_s", "s", 0.0, 60.0, CONFIG_FIELD(sim.gnss.faults.delay_s),
             "every epoch comes out this late, stamped with its measurement time"),
      Number("sim.faults.lidar_odometry_delay_s", "s", 0.0, 60.0,
             CONFIG_FIELD(estimation.lidar_odometry_delay_s),
             "each lidar odometry result reaches the EKF this late (a lagging source)"),

      Number("sim.campaign.min_route_m", "m", 1.0, 1e4, CONFIG_FIELD(campaign.min_route_m),
             "`sim --campaign`: deliveries between named places at least this far apart by route"),
      Number("sim.campaign.max_route_m", "m", 1.0, 1e4, CONFIG_FIELD(campaign.max_route_m),
             "... and at most this (>= min)"),
      Number("sim.campaign.obstacles", "-", 0, 20, CONFIG_FIELD(campaign.obstacles),
             "boxes placed on each route"),
      Number("sim.campaign.obstacle_height_m", "m", 0.05, 3.0,
             CONFIG_FIELD(campaign.obstacle_height_m),
             "their height: below the lidar's plane (~0.2 m) only the depth camera sees them"),
      Number("sim.campaign.mission_timeout_s", "s", 1.0, 1e5,
             CONFIG_FIELD(campaign.mission_timeout_s),
             "replaces navigation.mission_timeout_s in a campaign"),
      Number("sim.campaign.timeout_per_route_m_s", "s/m", 0.0, 100.0,
             CONFIG_FIELD(campaign.timeout_per_route_m_s),
             "a longer route's timeout: this per metre of it (4: driven at 0.25 m/s)"),
      Number("sim.campaign.gnss_outage_s", "s", 0.0, 60.0, CONFIG_FIELD(campaign.gnss_outage_s),
             "one GNSS outage of this length per mission; 0 = none"),
  };
  return keys;
}

#undef CONFIG_FIELD

// Keys that moved: the old name is refused naming the new one.
constexpr std::pair<std::string_view, std::string_view> kMovedKeys[] = {
    {"navigation.campaign_min_route_m", "sim.campaign.min_route_m"},
    {"navigation.campaign_max_route_m", "sim.campaign.max_route_m"},
    {"navigation.campaign_obstacles", "sim.campaign.obstacles"},
    {"navigation.campaign_obstacle_height_m", "sim.campaign.obstacle_height_m"},
    {"navigation.campaign_mission_timeout_s", "sim.campaign.mission_timeout_s"},
    {"navigation.campaign_gnss_outage_s", "sim.campaign.gnss_outage_s"},
    {"navigation.sim_pedestrians_yield", "sim.pedestrians_yield"},
    {"navigation.sim_pedestrian_patience_s", "sim.pedestrian_patience_s"},
    {"camera.sim_brightness_min", "sim.camera_brightness_min"},
    {"camera.sim_pixel_noise", "sim.camera_pixel_noise_dn"},
    {"navigation.lidar_x_m", "vehicle.lidar_x_m"},
    {"camera.mount_x_m", "vehicle.camera_x_m"},
    {"camera.mount_z_m", "vehicle.camera_z_m"},
    {"camera.pitch_deg", "vehicle.camera_pitch_deg"},
    {"estimation.gnss_antenna_x_m", "vehicle.gnss_antenna_x_m"},
    {"estimation.gnss_antenna_y_m", "vehicle.gnss_antenna_y_m"},
};

template <typename... F>
struct Overloaded : F... {
  using F::operator()...;
};

// Reads `d`'s key (or `key`, when given) into its field of `c` with its declared range.
void ReadKey(core::ConfigReader& r, const KeyDecl& d, std::string_view key,
             const std::vector<core::TaskSpec>& table, AppConfig& c) {
  std::visit(Overloaded{
                 [&](Field<bool> f) { r.Read(key, &f(c)); },
                 [&](Field<int> f) {
                   r.Read(key, &f(c), static_cast<int>(d.min), static_cast<int>(d.max));
                 },
                 [&](Field<double> f) { r.Read(key, &f(c), d.min, d.max); },
                 [&](Field<std::string> f) {
                   if (d.choices.empty()) {
                     r.Read(key, &f(c));
                   } else {
                     r.ReadChoice(key, &f(c), d.choices);
                   }
                 },
                 [&](Field<std::vector<std::string>> f) { r.Read(key, &f(c)); },
                 [&](Degrees f) {
                   double deg = f.radians(c) * 180.0 / M_PI;
                   r.Read(key, &deg, d.min, d.max);
                   f.radians(c) = deg * M_PI / 180.0;
                 },
                 [&](PerTask f) {
                   const std::string_view leaf = key.substr(key.rfind('.') + 1);
                   for (const core::TaskSpec& spec : table) {
                     int* value = &(c.tasks[spec.name].*f.member);
                     r.Read("tasks." + spec.name + "." + std::string(leaf), value,
                            static_cast<int>(d.min), static_cast<int>(d.max));
                   }
                 },
                 [](Parsed) {},
             },
             d.field);
}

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

// "0.45", "240", "1e5": a number as the doc shows it.
std::string FormatNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    long long n = static_cast<long long>(v);
    int zeros = 0;
    while (n != 0 && n % 10 == 0) {
      n /= 10;
      ++zeros;
    }
    if (zeros >= 4 && n > -10 && n < 10) return std::to_string(n) + "e" + std::to_string(zeros);
    return std::to_string(static_cast<long long>(v));
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

// The value of `d`'s field in `c`, as TOML.
std::string ValueOf(const KeyDecl& d, AppConfig& c) {
  std::string out;
  std::visit(Overloaded{
                 [&](Field<bool> f) { out = f(c) ? "true" : "false"; },
                 [&](Field<int> f) { out = std::to_string(f(c)); },
                 [&](Field<double> f) { out = FormatNumber(f(c)); },
                 [&](Field<std::string> f) { out = Quoted(f(c)); },
                 [&](Field<std::vector<std::string>> f) {
                   std::string list;
                   for (const auto& s : f(c)) list += (list.empty() ? "" : ", ") + Quoted(s);
                   out = "[" + list + "]";
                 },
                 [&](Degrees f) { out = FormatNumber(f.radians(c) * 180.0 / M_PI); },
                 [&](PerTask) { out = "the task table's"; },
                 [&](Parsed p) { out = p.default_value; },
             },
             d.field);
  return out;
}

ConfigKeyDoc DocOf(const KeyDecl& d) {
  AppConfig c;  // the defaults
  ConfigKeyDoc doc{d.key, d.unit, "-", ValueOf(d, c), d.doc};
  const bool numeric = std::holds_alternative<Field<int>>(d.field) ||
                       std::holds_alternative<Field<double>>(d.field) ||
                       std::holds_alternative<Degrees>(d.field) ||
                       std::holds_alternative<PerTask>(d.field);
  if (numeric) doc.range = "[" + FormatNumber(d.min) + ", " + FormatNumber(d.max) + "]";
  if (!d.choices.empty()) {
    std::string list;
    for (const auto& s : d.choices) list += (list.empty() ? "" : ", ") + s;
    doc.range = "{" + list + "}";
  }
  return doc;
}

}  // namespace

core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table) {
  auto file = core::ConfigFile::Load(path);
  if (!file.ok()) return file.status();
  core::ConfigReader r(*file);
  AppConfig c;
  c.path = path;
  c.files = file->files();
  for (const core::TaskSpec& spec : table) c.tasks[spec.name] = {spec.priority, spec.cpu};
  for (const KeyDecl& d : Declarations()) ReadKey(r, d, d.key, table, c);

  // A key under its old name: refused naming the new one (read into a copy, so that it is not
  // also reported as unknown).
  for (const auto& [old_key, new_key] : kMovedKeys) {
    if (!r.Has(old_key)) continue;
    for (const KeyDecl& d : Declarations()) {
      if (d.key != new_key) continue;
      AppConfig ignored;
      ReadKey(r, d, old_key, table, ignored);
      r.AddError(old_key, "has moved to '" + std::string(new_key) + "'");
    }
  }

  // A path in the config is relative to the folder of the file that sets it (an overlay's or
  // the file under it); a default one to the config file's.
  const auto resolve = [&](const char* key, const std::string& p) {
    const std::filesystem::path base = std::filesystem::path(r.FileOf(key)).parent_path();
    return p.empty() || std::filesystem::path(p).is_absolute()
               ? p
               : (base / p).lexically_normal().string();
  };
  c.site_path = resolve("site.settings", c.site_path);
  c.camera.segmentation_model = resolve("camera.segmentation_model", c.camera.segmentation_model);
  c.camera.folder = resolve("camera.folder", c.camera.folder);
  c.operator_key_file = resolve("safety.operator_key_file", c.operator_key_file);
  c.calibration_path = resolve("calibration.file", c.calibration_path);

  sim::SimulationOptions& so = c.sim;
  so.site_path = c.site_path;
  so.gnss.time_known_s = std::min(so.gnss.time_known_s, so.gnss.time_to_first_fix_s);
  if (c.camera.source == "folder" && c.camera.folder.empty())
    r.AddError("camera.folder", "camera.source = \"folder\" needs the recording's folder");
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

  EstimationConfig& est = c.estimation;
  est.ekf.use_magnetometer = est.use_magnetometer;
  NavigationConfig& nav = c.navigation;
  const VehicleConfig& v = c.vehicle;
  if (!(v.rear_overhang_m < v.length_m))
    r.AddError("vehicle.rear_overhang_m", "must be less than vehicle.length_m");
  // The simulator's car is the vehicle.
  so.vehicle.wheelbase_m = v.wheelbase_m;
  so.vehicle.length_m = v.length_m;
  so.vehicle.width_m = v.width_m;
  so.vehicle.rear_overhang_m = v.rear_overhang_m;
  so.vehicle.max_steering_rad = v.max_steering_rad;
  so.vehicle.steering_slew_radps = v.steering_rate_radps;
  so.vehicle.max_speed_mps = v.max_speed_mps;
  so.lidar_ahead_m = v.lidar_x_m;
  so.antenna_height_m = v.gnss_antenna_z_m;
  so.antenna_x_m = v.gnss_antenna_x_m;
  so.antenna_y_m = v.gnss_antenna_y_m;
  est.ekf.gnss_antenna_x_m = v.gnss_antenna_x_m;
  est.ekf.gnss_antenna_y_m = v.gnss_antenna_y_m;
  const std::array<IrMount, 3> ir = v.ir_mounts();
  for (std::size_t i = 0; i < ir.size(); ++i)
    so.ir_mounts[i] = {ir[i].x_m, ir[i].y_m, ir[i].yaw_rad};
  so.ir_height_m = v.ir_z_m;
  if (nav.ir_guard_m > 0.0 && nav.ir_guard_m <= 0.12) {
    r.AddError("navigation.ir_guard_m",
               "must be 0 (off) or beyond the firmware's 0.12 m IR stop, or it guards nothing");
  }
  if (c.campaign.max_route_m < c.campaign.min_route_m) {
    r.AddError("sim.campaign.max_route_m", "must be >= sim.campaign.min_route_m");
  }

  safety::SupervisorOptions& sv = c.supervisor;
  sv.inputs = c.safety;
  if (!c.check_ekf) {
    sv.ekf_unhealthy.action = safety::Action::kNone;
    sv.ekf_no_heading.action = safety::Action::kNone;
  }
  if (const core::Status s = sv.Validate(); !s.ok()) r.AddError("safety", s.message());
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  if (!c.calibration_path.empty()) AUTOPILOT_RETURN_IF_ERROR(ApplyCalibration(&c));
  return c;
}

std::vector<ConfigKeyDoc> ConfigKeyDocs() {
  std::vector<ConfigKeyDoc> out;
  for (const KeyDecl& d : Declarations()) out.push_back(DocOf(d));
  return out;
}

std::string FormatConfigDoc(bool markdown) {
  const std::vector<ConfigKeyDoc> keys = ConfigKeyDocs();
  std::string out;
  if (markdown) {
    out +=
        "# Config keys\n\n"
        "Generated by `autopilot config --doc --markdown > docs/config.md` from the declarations\n"
        "in `src/config/app_config.cpp`; do not edit. Every key is optional: an absent key keeps "
        "the\n"
        "default; an unknown key, a wrong type or a value out of range stops start-up naming the\n"
        "file and the line. Paths are relative to the config file's folder.\n\n";
    out += "| key | unit | range | default | doc |\n|---|---|---|---|---|\n";
    for (const ConfigKeyDoc& k : keys) {
      out += "| `" + k.key + "` | " + k.unit + " | " + k.range + " | `" + k.default_value + "` | " +
             k.doc + " |\n";
    }
    return out;
  }
  std::size_t w[4] = {3, 4, 5, 7};  // "key", "unit", "range", "default"
  for (const ConfigKeyDoc& k : keys) {
    w[0] = std::max(w[0], k.key.size());
    w[1] = std::max(w[1], k.unit.size());
    w[2] = std::max(w[2], k.range.size());
    w[3] = std::max(w[3], k.default_value.size());
  }
  const auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                       const std::string& d, const std::string& e) {
    std::string line;
    for (const auto& [cell, width] :
         {std::pair{&a, w[0]}, std::pair{&b, w[1]}, std::pair{&c, w[2]}, std::pair{&d, w[3]}}) {
      line += *cell + std::string(width - cell->size() + 2, ' ');
    }
    out += line + e + "\n";
  };
  row("key", "unit", "range", "default", "doc");
  for (const ConfigKeyDoc& k : keys) row(k.key, k.unit, k.range, k.default_value, k.doc);
  return out;
}

std::string FormatConfigValues(const AppConfig& config) {
  AppConfig c = config;
  std::string out;
  for (const KeyDecl& d : Declarations()) {
    if (std::holds_alternative<PerTask>(d.field)) {
      const auto member = std::get<PerTask>(d.field).member;
      const std::string leaf = std::string(d.key).substr(std::string("tasks.<task>.").size());
      for (const auto& [task, o] : c.tasks)
        out += "tasks." + task + "." + leaf + " = " + std::to_string(o.*member) + "\n";
    } else if (std::string(d.key) == "sim.script") {
      std::string list;
      for (const ScriptSegment& seg : c.script) {
        list += (list.empty() ? "\"" : ", \"") + FormatNumber(seg.duration_s) + " " +
                FormatNumber(seg.speed_mps) + " " + FormatNumber(seg.steering_rad) + "\"";
      }
      out += std::string(d.key) + " = [" + list + "]\n";
    } else {
      out += std::string(d.key) + " = " + ValueOf(d, c) + "\n";
    }
  }
  return out;
}

}  // namespace autopilot::config
