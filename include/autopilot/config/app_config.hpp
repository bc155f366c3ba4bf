#pragma once
// Everything the autopilot process reads from its config file, read strictly once at start.
// Each key's unit, range and doc are declared once, in app_config.cpp's table, bound to the field
// here that gives its default: `autopilot config --doc` (docs/config.md) is the reference.

#include <array>
#include <map>
#include <string>
#include <vector>

#include "autopilot/control/drive_gate.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/estimation/robot_ekf.hpp"
#include "autopilot/perception/camera_model.hpp"
#include "autopilot/safety/input_check.hpp"
#include "autopilot/safety/supervisor.hpp"
#include "autopilot/sim/campaign.hpp"
#include "autopilot/sim/simulation.hpp"
#include "autopilot/telemetry/foxglove_server.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"
#include "autopilot/telemetry/telemetry_task.hpp"

namespace autopilot::config {

struct TaskOverride {
  int priority = 0;
  int cpu = -1;
};

// One segment of the simulator's scripted test command: hold this for `duration_s`.
struct ScriptSegment {
  double duration_s = 0.0;
  double speed_mps = 0.0;
  double steering_rad = 0.0;
};

// A serial device of the robot.
struct SerialDeviceConfig {
  std::string port;
  int baud = 0;
};

// Where the GNSS bytes come from on the robot: "serial", "tcp" (a phone streaming NMEA) or "udp".
struct GnssSourceConfig {
  std::string kind = "serial";
  std::string port = "/dev/autopilot/gnss";  // packaging/99-autopilot.rules
  int baud = 38400;
  std::string host = "127.0.0.1";
  int net_port = 10110;
};

// [vehicle]: the robot, once: its chassis, its limits and where its sensors sit, in base_link
// (the rear axle's centre on the ground; x forward, y left, z up). The simulator, the local
// planner, the path follower, the drive behaviours, the costmap's lidar and IR, the camera and
// the steering calibration all take it from here.
struct VehicleConfig {
  double wheelbase_m = 0.26;
  double length_m = 0.45;  // the footprint, a rectangle
  double width_m = 0.34;
  double rear_overhang_m = 0.095;  // the footprint behind the rear axle
  double max_steering_rad = 0.45;  // the front wheels' angle limit
  double steering_rate_radps = 3.0;
  double max_speed_mps = 1.5;
  double lidar_x_m = 0.12;  // the X4's centre
  double camera_x_m = 0.2;  // the Astra
  double camera_z_m = 0.3;
  double camera_pitch_deg = 14.0;  // looking down
  double gnss_antenna_x_m = 0.0;   // the EKF's lever arm
  double gnss_antenna_y_m = 0.0;
  double gnss_antenna_z_m = 0.35;
  // The three IR rangers on the front bumper (left, centre, right; the sides mirrored in y).
  double ir_centre_x_m = 0.355;
  double ir_side_x_m = 0.34;
  double ir_side_y_m = 0.12;
  double ir_side_yaw_rad = 0.5;
  double ir_z_m = 0.08;

  double front_m() const { return length_m - rear_overhang_m; }  // front edge ahead of the axle
  // The tightest turn: wheelbase / tan(max steering).
  double turning_radius_m() const;
  std::array<sim::IrMount, 3> ir_mounts() const;
};

// [estimation]: the EKF (its origin is the site's) and the inputs' calibration.
struct EstimationConfig {
  estimation::RobotEkf::Options ekf;
  bool use_magnetometer = true;
  double mag_hard_iron_ut[3] = {0.0, 0.0, 0.0};  // subtracted from the raw field, base_link axes
  // Soft iron: the field is mag_soft_iron * (raw - hard iron); identity = none (row-major).
  double mag_soft_iron[9] = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  // Speed from the motor's duty (there is no wheel encoder): duty x motor_full_duty_speed_mps
  // (the firmware's duty map; the drive-speed calibration's figure), fused with a standard
  // deviation of motor_speed_stddev_mps + motor_speed_stddev_fraction x |speed| at 10 Hz while
  // the duty has been steady for motor_speed_settle_s (the motor's lag). It carries the speed
  // where the lidar odometry has too few points and the GNSS is out. 0 stddev = off.
  double motor_full_duty_speed_mps = 1.5;
  double motor_speed_stddev_mps = 0.0;
  double motor_speed_stddev_fraction = 0.15;
  double motor_speed_settle_s = 0.5;
  // With motor_time_constant_s > 0 the speed is measured through changes of duty too: the motor
  // as a first-order lag of this time constant with this acceleration cap (the drive-speed
  // calibration's step response).
  double motor_time_constant_s = 0.0;
  double motor_max_accel_mps2 = 1.5;
  // Zero-velocity updates: the motor without duty this long means the car stands; the speed
  // measured then is 0 with this standard deviation.
  double zero_velocity_after_s = 0.5;
  double zero_velocity_stddev_mps = 0.02;
  // Sim fault (sim.faults.lidar_odometry_delay_s): each lidar odometry result reaches the EKF
  // this late, with its own sample times: a source lagging by seconds.
  double lidar_odometry_delay_s = 0.0;
  // Map matching: a scan against the site map's building walls every map_match_interval_s
  // (0 = off), fused by the EKF as an absolute pose; the lidar's mount ahead of base_link.
  double map_match_interval_s = 0.5;
  // What the scan is matched against: the site map's building outlines, a lidar map of the
  // site (`autopilot map build`: map_server's map.yaml + map.pgm, in the site's ENU frame), or
  // both (the lidar map where it has seen, the outlines beyond it).
  std::string map_source = "outlines";  // "outlines", "lidar-map" or "both"
  std::string lidar_map;                // the lidar map's YAML, relative to the config file
  // Lidar odometry's matcher: "keyscan" (MRPT ICP against a keyscan) or "scan-to-map" (a local
  // voxel map of recent scans, moving things kept out; estimation::ScanToMapOdometry).
  std::string lidar_odometry_matcher = "keyscan";
};

// [navigation]: the delivery mission (routing, costmap, local planner, path follower).
struct NavigationConfig {
  double mission_timeout_s = 600.0;  // a mission not arrived by then fails
  double max_speed_mps = 1.0;        // the path follower's cruise
  double arrival_tolerance_m = 0.3;  // estimate this close to the route's end and stopped
  double look_ahead_m = 6.0;         // local planner horizon
  double costmap_window_m = 12.0;    // local costmap edge
  double costmap_resolution_m = 0.1;
  double blocked_confirm_s = 3.0;  // kBlocked this long (not a passing pedestrian): re-route
  // No forward command while an IR ranger reads nearer than this, 0 = off: the firmware latches
  // a stop (an operator's resume) at its ir_stop_mm (120 mm) with one.
  double ir_guard_m = 0.2;
  double failsafe_timeout_s = 20.0;  // driving refused by safety this long: the mission fails
  int max_reroutes = 5;
  // Where the robot knows it starts (the simulator's start place, `run --at PLACE`) and has no
  // converged position this long after the start (GNSS too weak beside a building), the EKF is
  // told that place, on the way nearest it, with start_pose_stddev_m: map matching takes over.
  double start_pose_after_s = 10.0;
  double start_pose_stddev_m = 4.0;
  // A goal that cannot go in this long (no position, or safety refusing to drive) fails the
  // mission with the reason (the estimate's, the GNSS fix's satellites and HDOP, the
  // supervisor's), instead of its timeout; 0 = wait for mission_timeout_s.
  double start_timeout_s = 60.0;
  // Driving without getting on: the route progress not 0.5 m further this long (boxed in where
  // the local plan looks free but the swept arc is not) is a blocked route: re-route. 0 = off.
  double no_progress_s = 30.0;
  // The route kept this far off the map's building walls where its way is drawn nearer
  // (mapping::WallClearance); 0 = the ways as drawn.
  double route_wall_clearance_m = 0.8;
  // Simulator knobs, read from [sim]: with a goal pedestrians give way to the robot
  // (sim.pedestrians_yield), and one kept waiting sim.pedestrian_patience_s walks around it.
  bool sim_pedestrians_yield = true;
  double sim_pedestrian_patience_s = 4.0;
};

// [camera]: the Orbbec Astra (colour through V4L2, depth through OpenNI2 on the robot; the
// simulator renders both).
struct CameraConfig {
  bool depth = false;     // depth obstacles into the costmap
  int depth_width = 160;  // the depth frame's size (the Astra's 640x480 binned)
  int depth_height = 120;
  double depth_rate_hz = 10.0;
  double obstacle_memory_s = 3.0;  // camera obstacle points are kept this long
  // RGB-D visual odometry on the registered colour frames (sim: rendered), fused by the EKF.
  // Needs depth; 320x240 frames give it enough features.
  bool visual_odometry = false;
  // Simulator knobs, read from [sim] (camera_brightness_min, camera_pixel_noise_dn): the scene's
  // brightness is drawn per run from [sim_brightness_min, 1.2] by the seed (overcast dusk to
  // bright noon), and each pixel gets Gaussian noise of sim_pixel_noise DN.
  double sim_brightness_min = 0.6;
  double sim_pixel_noise = 2.0;
  // Road segmentation (ENet, on the colour frames at their size, a multiple of 8): the road's
  // edges on the ground, matched to the map's drivable-surface outline, localise the robot
  // across the way it drives (ROAD_MATCH, fused by the EKF as a map match).
  bool road_edges = false;
  // The segmentation's not-road region into the costmap: per image column the near boundary of
  // what is not road (within road_obstacle_max_range_m, not-road probability at least
  // road_obstacle_min_confidence) as obstacle points that live obstacle_memory_s.
  bool road_obstacles = false;
  double road_obstacle_max_range_m = 4.0;
  double road_obstacle_min_confidence = 0.7;
  double segmentation_interval_s = 0.5;  // at most one segmentation this often
  // ENet weights; relative to the config's folder (resolved once loaded).
  std::string segmentation_model = "../models/enet_road.pt";
  // libtorch's intra-op threads for ENet. Its OpenMP workers spin between and after
  // parallel ops (libgomp's default wait policy), taking that core from the fixed-rate loops:
  // with 2 threads, two sims side by side on this 2-core machine took 2.5-4x the wall time of
  // 1 thread. More than 1 only where cores are spare, or with OMP_WAIT_POLICY=PASSIVE set.
  int segmentation_threads = 1;
  // A frame whose ground is flatter (grey levels per pixel) or more clipped than this is not
  // read: a covered lens, the sky, a blur, an exposure far off (RoadSegmentation::usable).
  double segmentation_min_texture = 1.3;
  double segmentation_max_clipped = 0.25;

  // The robot's camera (`autopilot run`; the simulator renders its own): "astra" = colour from
  // V4L2 (colour_device, "" = none) and depth from OpenNI2 (depth_uri, "" = the first device,
  // or an .oni recording); "folder" = a recording (frames.csv with colour images and 16-bit mm
  // depth PNGs) replayed on the clock, for the bench. Frames go out at depth_rate_hz at most.
  std::string source = "astra";
  std::string colour_device = "/dev/video0";
  std::string depth_uri;
  std::string folder;        // relative paths to the config's folder
  bool folder_loop = false;  // replay the folder again at its end
  int capture_width = 640;   // the devices' mode, px (scaled to depth_width x depth_height)
  int capture_height = 480;
  double capture_rate_hz = 30.0;

  bool segmentation() const { return road_edges || road_obstacles; }          // ENet runs
  bool frames() const { return depth || visual_odometry || segmentation(); }  // the camera runs
  bool colour() const { return visual_odometry || segmentation(); }           // with RGB frames
};

// The depth (and registered colour) camera as a pinhole: the Astra's 640x480 intrinsics
// (f 570 px) binned to depth_width x depth_height, at the vehicle's camera mount.
perception::PinholeCamera DepthCameraOf(const CameraConfig& camera, const VehicleConfig& vehicle);

// [web]: the delivery page (src/app/web_console.hpp), served with its own Foxglove WebSocket.
struct WebConfig {
  bool enabled = false;
  std::string bind = "127.0.0.1";  // this host only, unless configured
  int port = 8080;                 // 0: any free port (printed)
  std::string token_file;          // the operator's token (hex, chmod 600); "" = no goals sent
};

// [fleet]: the VDA 5050 link to a fleet manager over MQTT (fleet::MqttLink, fleet::FleetNode).
struct FleetConfig {
  bool enabled = false;
  std::string host = "127.0.0.1";
  int port = 8883;
  std::string interface_name = "uagv";
  std::string manufacturer = "Autopilot";
  std::string serial;            // the robot's serial number: its topics and client id
  std::string ca_file;           // TLS: the broker's CA ("" = no TLS, refused unless insecure)
  std::string cert_file;         // TLS client certificate ("" = none)
  std::string key_file;          // its key
  std::string credentials_file;  // "username\npassword", mode 0600 ("" = none)
  bool insecure = false;         // allow a broker without TLS
  int keepalive_s = 15;
  double state_period_s = 1.0;
  int outbox_messages = 256;
  double battery_full_v = 25.2;  // 100 % (6S LiPo); 0 % is safety.battery_critical_v
};

struct AppConfig {
  std::string path;
  std::vector<std::string> files;  // path, then each file it overlays (overlay_of)
  VehicleConfig vehicle;
  CameraConfig camera;
  // sim
  // `autopilot sim --campaign N`, read from [sim.campaign]: what sim::PlanCampaign draws.
  sim::CampaignOptions campaign;
  sim::SimulationOptions sim = [] {
    sim::SimulationOptions o;
    o.start_place = "Hale Library";
    return o;
  }();
  std::vector<ScriptSegment> script;
  // run
  // The names packaging/99-autopilot.rules gives the adapters.
  SerialDeviceConfig lidar{"/dev/autopilot/lidar", 128000};
  SerialDeviceConfig link{"/dev/autopilot/mega", 500000};
  GnssSourceConfig gnss;
  // both
  safety::InputCheckOptions safety = [] {
    safety::InputCheckOptions o;
    o.required = {"SCAN", "IMU", "MEGA_STATE"};
    return o;
  }();
  safety::SupervisorOptions supervisor;
  bool check_ekf = true;          // false: the supervisor's EKF health and heading checks off
  std::string operator_key_file;  // HMAC key of operator commands; "" = none accepted
  // The site's settings (origin of the ENU frame); relative to the config's folder until loaded.
  std::string site_path = "../maps/campus/site.toml";
  telemetry::LcmSinkOptions sink;
  telemetry::TelemetryOptions telemetry;
  telemetry::FoxgloveServerOptions foxglove;  // [foxglove]
  WebConfig web;
  FleetConfig fleet;
  control::DriveGateOptions drive_gate;
  EstimationConfig estimation;
  // calibration.file: the calibration tools' file (`autopilot calibrate ... --out`), "" = none.
  // Its [magnetometer] block replaces estimation.mag_* (and makes the heading known at rest).
  std::string calibration_path;
  NavigationConfig navigation;
  // [tasks.<name>] priority / cpu, for the tasks of `table` only.
  std::map<std::string, TaskOverride> tasks;
};

// Reads `path`; the [tasks.*] tables may name only tasks of `table`. Every error names the
// key, the file and the line.
core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table);

// One declared key as `autopilot config --doc` shows it.
struct ConfigKeyDoc {
  std::string key;            // dotted: "navigation.ir_guard_m"; "tasks.<task>.cpu" for each task
  std::string unit;           // "m", "m/s", "s", "Hz", ...; "-" for none
  std::string range;          // "[0, 1]", "{astra, folder}"; "-" for flags, text and lists
  std::string default_value;  // a default-constructed AppConfig's, as TOML
  std::string doc;            // one line
};

// Every key LoadAppConfig reads, grouped by table.
std::vector<ConfigKeyDoc> ConfigKeyDocs();

// Every key as `config` has it ("key = value", TOML), the defaults included: what a run reads.
std::string FormatConfigValues(const AppConfig& config);

// ConfigKeyDocs() as an aligned text table, or as docs/config.md (a Markdown table).
std::string FormatConfigDoc(bool markdown);

}  // namespace autopilot::config
