#include "autopilot/config/app_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/calibration/calibration_file.hpp"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;
namespace {

TEST(AppConfigTest, ShippedConfigsLoad) {
  for (const char* name : {"sim.toml", "robot.toml"}) {
    const std::string path = std::string(AUTOPILOT_SOURCE_DIR) + "/config/" + name;
    auto c = LoadAppConfig(path, TaskSpecs());
    ASSERT_TRUE(c.ok()) << c.status().message();
    EXPECT_EQ(c->tasks.size(), TaskTable().size());
    EXPECT_FALSE(c->safety.required.empty());
    EXPECT_TRUE(c->site_path.ends_with("maps/campus/site.toml")) << c->site_path;
    EXPECT_EQ(c->tasks.at(kDriveGateTask).priority, 80);
    EXPECT_NE(c->sink.lcm_url.find("ttl=0"), std::string::npos)
        << name << ": LCM must default to loopback only";
  }
}

TEST(AppConfigTest, TaskTablesOnlyNameTasksOfTheTable) {
  const std::string path = ::testing::TempDir() + "/tasks.toml";
  std::ofstream(path) << "[tasks.drive_gate]\ncpu = 1\n\n[tasks.teleporter]\npriority = 60\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(path + ":5: unknown key 'tasks.teleporter.priority'"),
            std::string::npos)
      << c.status().message();
}

TEST(AppConfigTest, ABadScriptSegmentIsNamed) {
  const std::string path = ::testing::TempDir() + "/script.toml";
  std::ofstream(path) << "[sim]\nscript = [\"2 0 0\", \"fast 1 0\"]\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(path + ":2: key 'sim.script' segment \"fast 1 0\" must be"),
            std::string::npos)
      << c.status().message();
}

// The robot's camera: a recording's folder is relative to the config; a folder source without
// one, or an unknown source, stops start-up naming the key.
TEST(AppConfigTest, CameraSourceKeys) {
  const std::string dir = ::testing::TempDir() + "/camera_config";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/robot.toml";
  std::ofstream(path) << "[camera]\ndepth = true\nsource = \"folder\"\nfolder = \"bench\"\n"
                         "folder_loop = true\nroad_obstacles = true\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->camera.source, "folder");
  EXPECT_EQ(c->camera.folder, std::filesystem::path(dir + "/bench").lexically_normal().string());
  EXPECT_TRUE(c->camera.folder_loop);
  EXPECT_TRUE(c->camera.segmentation());
  EXPECT_TRUE(c->camera.colour());
  std::ofstream(path) << "[camera]\nsource = \"folder\"\n";
  c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("camera.folder"), std::string::npos) << c.status().message();
  std::ofstream(path) << "[camera]\nsource = \"kinect\"\n";
  c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(path + ":2: key 'camera.source'"), std::string::npos)
      << c.status().message();
}

TEST(AppConfigTest, ALidarMapSourceNeedsItsMap) {
  const std::string dir = ::testing::TempDir() + "/lidar_map_config";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/robot.toml";
  std::ofstream(path) << "[estimation]\nmap_source = \"both\"\nlidar_map = \"site/map.yaml\"\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->estimation.map_source, "both");
  EXPECT_EQ(c->estimation.lidar_map,
            std::filesystem::path(dir + "/site/map.yaml").lexically_normal().string());
  std::ofstream(path) << "[estimation]\nmap_source = \"lidar-map\"\n";
  c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("needs estimation.lidar_map"), std::string::npos)
      << c.status().message();
  std::ofstream(path) << "[estimation]\nmap_source = \"grid\"\n";
  c = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("estimation.map_source"), std::string::npos)
      << c.status().message();
}

TEST(AppConfigTest, TableRowsAreValid) {
  for (const auto& row : TaskTable()) EXPECT_TRUE(row.spec.Validate().ok()) << row.spec.name;
  for (const auto& ch : ChannelTable()) EXPECT_FALSE(ch.type.empty()) << ch.name;
}

// The rows named here, from the table.
std::vector<TaskRow> Rows(const std::vector<std::string>& names) {
  std::vector<TaskRow> out;
  for (const auto& row : TaskTable()) {
    if (std::find(names.begin(), names.end(), row.spec.name) != names.end()) out.push_back(row);
  }
  EXPECT_EQ(out.size(), names.size());
  return out;
}

TEST(TaskTableTest, CheckWiringRefusesAnUnpublishedInputAndASecondWriter) {
  const std::vector<std::string> sim = {"sim_devices",   "safety_supervisor", "mega_link",
                                        "drive_gate",    "lidar_driver",      "gnss_driver",
                                        "ekf",           "lidar_odometry",    "costmap",
                                        "local_planner", "path_controller",   "mission",
                                        "telemetry"};
  EXPECT_TRUE(CheckWiring(Rows(sim), ExternalChannels()).ok())
      << CheckWiring(Rows(sim), ExternalChannels()).message();
  // The script beside the controller: two writers of CONTROL_COMMAND.
  std::vector<std::string> both = sim;
  both.push_back("sim_script");
  const core::Status two = CheckWiring(Rows(both), ExternalChannels());
  EXPECT_FALSE(two.ok());
  EXPECT_NE(two.message().find("CONTROL_COMMAND has two writers: path_controller and sim_script"),
            std::string::npos)
      << two.message();
  // No mission: nothing publishes the route the local planner reads.
  std::vector<std::string> no_mission = sim;
  no_mission.erase(std::find(no_mission.begin(), no_mission.end(), "mission"));
  const core::Status unread = CheckWiring(Rows(no_mission), ExternalChannels());
  EXPECT_FALSE(unread.ok());
  EXPECT_NE(unread.message().find("local_planner reads ROUTE, which no task of this run publishes"),
            std::string::npos)
      << unread.message();
  // The robot waiting without a mission: no controller, and the gate drives zero.
  EXPECT_TRUE(
      CheckWiring(Rows({"safety_supervisor", "mega_link", "drive_gate", "lidar_driver",
                        "gnss_driver", "ekf", "lidar_odometry", "map_matching", "telemetry"}),
                  ExternalChannels())
          .ok());
  // Without the operator's channels as external, the supervisor's inputs have no publisher.
  EXPECT_FALSE(CheckWiring(Rows(sim), {}).ok());
  // Optional inputs ("NAME?") need no publisher: the costmap without a camera.
  EXPECT_TRUE(CheckWiring(Rows({"costmap", "lidar_driver", "mega_link", "ekf", "drive_gate",
                                "safety_supervisor", "gnss_driver", "path_controller",
                                "local_planner", "mission", "lidar_odometry"}),
                          ExternalChannels())
                  .ok());
}

TEST(TaskTableTest, FormatsEveryRowWithItsChannels) {
  const std::string t = FormatTaskTable(Rows({"ekf", "path_controller"}));
  EXPECT_NE(t.find("ekf                each IMU                  2 ms   75  any  IMU, GNSS_FIX"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("path_controller    50 Hz                     2 ms   65  any  LOCAL_PATH"),
            std::string::npos)
      << t;
  EXPECT_NE(t.find("-> CONTROL_COMMAND"), std::string::npos) << t;
}

// The calibration tools' file reaches the estimator: the [magnetometer] block written by
// `autopilot calibrate mag` replaces the config's hard iron and makes the heading known at rest;
// a broken calibration file stops start-up naming it.
TEST(AppConfigTest, CalibrationFileMagnetometerReachesTheEstimator) {
  calibration::MagCorrection m;
  m.hard_iron_ut = Eigen::Vector3d(12.0, -7.0, 30.0);
  m.soft_iron = Eigen::Vector3d(1.1, 0.9, 1.0).asDiagonal();
  m.field_strength_ut = 47.9;
  const std::string cal =
      std::filesystem::path(::testing::TempDir() + "/calibration.toml").lexically_normal().string();
  std::ofstream(cal) << calibration::MagnetometerBlock(m, "test");
  const std::string path = ::testing::TempDir() + "/with_calibration.toml";
  std::ofstream(path) << "[calibration]\nfile = \"calibration.toml\"\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->calibration_path, cal);
  EXPECT_NEAR(c->estimation.mag_hard_iron_ut[0], 12.0, 1e-6);
  EXPECT_NEAR(c->estimation.mag_hard_iron_ut[2], 30.0, 1e-6);
  EXPECT_NEAR(c->estimation.mag_soft_iron[0], 1.1, 1e-6);
  EXPECT_NEAR(c->estimation.mag_soft_iron[4], 0.9, 1e-6);
  EXPECT_NEAR(c->estimation.ekf.mag_expected_norm_ut, 47.9, 1e-6);
  EXPECT_TRUE(c->estimation.ekf.use_magnetometer);
  EXPECT_TRUE(c->estimation.ekf.mag_initialises_heading);

  std::ofstream(cal) << "[magnetometer]\nhard_iron_x = 1.0\n";
  auto bad = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(cal), std::string::npos) << bad.status().message();
  std::ofstream(path) << "[calibration]\nfile = \"missing.toml\"\n";
  auto missing = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("calibration.file"), std::string::npos)
      << missing.status().message();
}

// `autopilot config --doc`: every declared key once, in the text table with its unit, range
// and default, and in the Markdown table.
TEST(AppConfigTest, ConfigDocShowsEveryDeclaredKey) {
  const std::vector<ConfigKeyDoc> keys = ConfigKeyDocs();
  ASSERT_GT(keys.size(), 130u);
  const std::string text = FormatConfigDoc(false);
  const std::string markdown = FormatConfigDoc(true);
  std::set<std::string> seen;
  for (const ConfigKeyDoc& k : keys) {
    EXPECT_TRUE(seen.insert(k.key).second) << k.key << " is declared twice";
    EXPECT_FALSE(k.unit.empty() || k.range.empty() || k.default_value.empty() || k.doc.empty())
        << k.key;
    std::istringstream lines(text);
    std::string line;
    bool found = false;
    while (std::getline(lines, line)) {
      if (line.rfind(k.key + " ", 0) != 0) continue;
      found = line.find(" " + k.unit + " ") != std::string::npos &&
              line.find(" " + k.range + " ") != std::string::npos &&
              line.find(" " + k.default_value + " ") != std::string::npos && line.ends_with(k.doc);
    }
    EXPECT_TRUE(found) << k.key << " is not a row of\n" << text;
    EXPECT_NE(markdown.find("| `" + k.key + "` | " + k.unit + " | " + k.range + " | `" +
                            k.default_value + "` | " + k.doc + " |\n"),
              std::string::npos)
        << k.key;
  }
  EXPECT_NE(text.find("navigation.ir_guard_m"), std::string::npos);
  const auto ir = std::find_if(keys.begin(), keys.end(), [](const ConfigKeyDoc& k) {
    return k.key == "navigation.ir_guard_m";
  });
  ASSERT_NE(ir, keys.end());
  EXPECT_EQ(ir->unit, "m");
  EXPECT_EQ(ir->range, "[0, 1]");
  EXPECT_EQ(ir->default_value, "0.2");  // NavigationConfig's initialiser
}

// docs/config.md is `autopilot config --doc --markdown`: regenerate it when a declaration changes.
TEST(AppConfigTest, DocsConfigMdIsTheGeneratedTable) {
  std::ifstream in(std::string(AUTOPILOT_SOURCE_DIR) + "/docs/config.md", std::ios::binary);
  std::ostringstream committed;
  committed << in.rdbuf();
  EXPECT_TRUE(committed.str() == FormatConfigDoc(true))
      << "docs/config.md is stale: autopilot config --doc --markdown > docs/config.md";
}

// Every declared key is read (a file with all of them at their defaults loads: an unread one
// would be an unknown key), and every default lies in its range.
TEST(AppConfigTest, EveryDeclaredKeyIsReadAndItsDefaultIsInRange) {
  const std::string path = ::testing::TempDir() + "/all_keys.toml";
  {
    std::ofstream out(path);
    for (const ConfigKeyDoc& k : ConfigKeyDocs()) {
      std::string key = k.key;
      if (key.starts_with("tasks.<task>.")) continue;  // defaults from the task table
      out << key << " = " << k.default_value << "\n";
    }
  }
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().message();
  const AppConfig defaults;
  EXPECT_EQ(c->navigation.ir_guard_m, defaults.navigation.ir_guard_m);
  EXPECT_EQ(c->sim.start_place, defaults.sim.start_place);
  EXPECT_EQ(c->safety.required, defaults.safety.required);
}

// A value outside its declared range stops start-up naming the file, the line and the key: for
// every numeric key, its maximum plus one.
TEST(AppConfigTest, AValueOutsideItsDeclaredRangeIsRefused) {
  const std::string path = ::testing::TempDir() + "/out_of_range.toml";
  int checked = 0;
  for (const ConfigKeyDoc& k : ConfigKeyDocs()) {
    if (k.range.empty() || k.range[0] != '[') continue;
    const double max = std::strtod(k.range.c_str() + k.range.find(", ") + 2, nullptr);
    std::string key = k.key;
    if (key.starts_with("tasks.<task>.")) key = "tasks.drive_gate." + key.substr(13);
    std::ostringstream value;
    if (max == std::floor(max)) {
      value << static_cast<long long>(max) + 1;
    } else {
      value << std::setprecision(17) << max + 1.0;
    }
    std::ofstream(path) << "# line 1\n" << key << " = " << value.str() << "\n";
    auto c = LoadAppConfig(path, TaskSpecs());
    ASSERT_FALSE(c.ok()) << key << " = " << value.str();
    EXPECT_NE(c.status().message().find(path + ":2: key '" + key + "' = "), std::string::npos)
        << c.status().message();
    EXPECT_NE(c.status().message().find("is out of range ["), std::string::npos)
        << c.status().message();
    ++checked;
  }
  EXPECT_GT(checked, 100);
  std::ofstream(path) << "[vehicle]\ncamera_z_m = 0.005\n";
  auto z = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(z.ok());
  EXPECT_NE(z.status().message().find(
                path + ":2: key 'vehicle.camera_z_m' = 0.005 is out of range [0.01, 3]"),
            std::string::npos)
      << z.status().message();
  // The cross-checks after the ranges.
  std::ofstream(path) << "[navigation]\nir_guard_m = 0.1\n";
  auto ir = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(ir.ok());
  EXPECT_NE(ir.status().message().find(path + ":2: key 'navigation.ir_guard_m' must be 0 (off)"),
            std::string::npos)
      << ir.status().message();
  std::ofstream(path) << "[sim.campaign]\nmin_route_m = 50.0\nmax_route_m = 40.0\n";
  auto routes = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(routes.ok());
  EXPECT_NE(routes.status().message().find(
                path + ":3: key 'sim.campaign.max_route_m' must be >= sim.campaign.min_route_m"),
            std::string::npos)
      << routes.status().message();
}

// The simulator's knobs are read from [sim] and [sim.campaign]; the robot's config has none.
TEST(AppConfigTest, SimulatorKnobsLiveUnderSim) {
  auto sim = LoadAppConfig(std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml", TaskSpecs());
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  EXPECT_EQ(sim->campaign.mission_timeout_s, 180.0);
  EXPECT_EQ(sim->campaign.obstacles, 2);
  EXPECT_TRUE(sim->navigation.sim_pedestrians_yield);
  std::ifstream in(std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml");
  std::string line;
  while (std::getline(in, line)) {
    EXPECT_EQ(line.rfind("[sim", 0), std::string::npos) << line;
    EXPECT_EQ(line.rfind("sim", 0), std::string::npos) << line;
  }
  const std::string path = ::testing::TempDir() + "/sim_knobs.toml";
  std::ofstream(path) << "[sim]\npedestrian_patience_s = 600.0\ncamera_pixel_noise_dn = 5.0\n"
                         "[sim.campaign]\nobstacles = 4\nobstacle_height_m = 0.15\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->navigation.sim_pedestrian_patience_s, 600.0);
  EXPECT_EQ(c->camera.sim_pixel_noise, 5.0);
  EXPECT_EQ(c->campaign.obstacles, 4);
  EXPECT_EQ(c->campaign.obstacle_height_m, 0.15);
}

// A key that moved to [sim] is refused under its old name, naming the file, the line and the
// new name (and only once: not also as an unknown key).
TEST(AppConfigTest, AMovedKeyUnderItsOldNameIsRefused) {
  const std::string path = ::testing::TempDir() + "/moved.toml";
  const std::vector<std::pair<std::string, std::string>> moved = {
      {"[navigation]\ncampaign_obstacles = 2\n",
       "'navigation.campaign_obstacles' has moved to "
       "'sim.campaign.obstacles'"},
      {"[navigation]\nsim_pedestrians_yield = true\n",
       "'navigation.sim_pedestrians_yield' has moved to 'sim.pedestrians_yield'"},
      {"[navigation]\ncampaign_mission_timeout_s = 180.0\n",
       "'navigation.campaign_mission_timeout_s' has moved to 'sim.campaign.mission_timeout_s'"},
      {"[camera]\nsim_pixel_noise = 2.0\n",
       "'camera.sim_pixel_noise' has moved to 'sim.camera_pixel_noise_dn'"},
      {"[navigation]\nlidar_x_m = 0.12\n",
       "'navigation.lidar_x_m' has moved to 'vehicle.lidar_x_m'"},
      {"[camera]\npitch_deg = 14.0\n",
       "'camera.pitch_deg' has moved to 'vehicle.camera_pitch_deg'"},
  };
  for (const auto& [text, what] : moved) {
    std::ofstream(path) << text;
    auto c = LoadAppConfig(path, TaskSpecs());
    ASSERT_FALSE(c.ok()) << text;
    EXPECT_NE(c.status().message().find(path + ":2: key " + what), std::string::npos)
        << c.status().message();
    EXPECT_EQ(c.status().message().find("unknown key"), std::string::npos) << c.status().message();
  }
}

// One robot: [vehicle] is robot.toml's, and sim.toml (an overlay on it) drives the same car; the
// simulator's vehicle, the planner's turn and the camera's mount all come from it.
TEST(AppConfigTest, TheSimulatorDrivesTheVehicleOfRobotToml) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/config/";
  auto robot = LoadAppConfig(dir + "robot.toml", TaskSpecs());
  auto sim = LoadAppConfig(dir + "sim.toml", TaskSpecs());
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  const auto vehicle_lines = [](const AppConfig& c) {
    std::istringstream in(FormatConfigValues(c));
    std::string out;
    for (std::string line; std::getline(in, line);)
      if (line.rfind("vehicle.", 0) == 0) out += line + "\n";
    return out;
  };
  EXPECT_FALSE(vehicle_lines(*robot).empty());
  EXPECT_EQ(vehicle_lines(*sim), vehicle_lines(*robot));
  EXPECT_EQ(sim->sim.vehicle.wheelbase_m, sim->vehicle.wheelbase_m);
  EXPECT_EQ(sim->sim.vehicle.width_m, sim->vehicle.width_m);
  EXPECT_EQ(sim->sim.lidar_ahead_m, sim->vehicle.lidar_x_m);
  EXPECT_NEAR(sim->vehicle.turning_radius_m(), 0.26 / std::tan(0.45), 1e-12);
  // What only the simulator has is sim.toml's; the rest is robot.toml's.
  EXPECT_TRUE(sim->supervisor.auto_arm);
  EXPECT_FALSE(robot->supervisor.auto_arm);
  EXPECT_EQ(sim->navigation.route_wall_clearance_m, robot->navigation.route_wall_clearance_m);
}

// A value from a user's file: a new vehicle reaches every part that drives it.
TEST(AppConfigTest, AVehicleBlockSetsTheSimulatorsCarAndItsSensors) {
  const std::string path = ::testing::TempDir() + "/vehicle.toml";
  std::ofstream(path) << "[vehicle]\nwheelbase_m = 0.5\nlength_m = 0.8\nwidth_m = 0.5\n"
                         "rear_overhang_m = 0.15\nlidar_x_m = 0.3\ngnss_antenna_x_m = 0.2\n"
                         "ir_side_y_m = 0.2\n";
  auto c = LoadAppConfig(path, TaskSpecs());
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->sim.vehicle.wheelbase_m, 0.5);
  EXPECT_EQ(c->sim.vehicle.length_m, 0.8);
  EXPECT_EQ(c->sim.vehicle.rear_overhang_m, 0.15);
  EXPECT_EQ(c->sim.lidar_ahead_m, 0.3);
  EXPECT_EQ(c->sim.antenna_x_m, 0.2);
  EXPECT_EQ(c->estimation.ekf.gnss_antenna_x_m, 0.2);
  EXPECT_EQ(c->sim.ir_mounts[0].y_m, 0.2);
  EXPECT_EQ(c->sim.ir_mounts[2].y_m, -0.2);
  EXPECT_NEAR(c->vehicle.front_m(), 0.65, 1e-12);
  std::ofstream(path) << "[vehicle]\nlength_m = 0.4\nrear_overhang_m = 0.5\n";
  auto bad = LoadAppConfig(path, TaskSpecs());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find(
                path + ":3: key 'vehicle.rear_overhang_m' must be less than vehicle.length_m"),
            std::string::npos)
      << bad.status().message();
}

}  // namespace
}  // namespace autopilot::app
