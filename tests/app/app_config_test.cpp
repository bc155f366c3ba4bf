#include "app_config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "autopilot/calibration/calibration_file.hpp"
#include "task_table.hpp"

namespace autopilot::app {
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
  const std::vector<std::string> sim = {"sim_devices",    "safety_supervisor", "mega_link",
                                        "drive_gate",     "lidar_driver",      "gnss_driver",
                                        "ekf",            "lidar_odometry",    "costmap",
                                        "local_planner",  "path_controller",   "mission",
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

}  // namespace
}  // namespace autopilot::app
