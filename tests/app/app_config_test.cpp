#include "app_config.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "task_table.hpp"

namespace autopilot::app {
namespace {

TEST(AppConfigTest, ShippedConfigsLoad) {
  for (const char* name : {"sim.toml", "robot.toml"}) {
    const std::string path = std::string(AUTOPILOT_SOURCE_DIR) + "/config/" + name;
    auto c = LoadAppConfig(path, TaskTable());
    ASSERT_TRUE(c.ok()) << c.status().message();
    EXPECT_EQ(c->tasks.size(), TaskTable().size());
    EXPECT_EQ(c->tasks.at(kDriveGateTask).priority, 80);
    EXPECT_NE(c->sink.lcm_url.find("ttl=0"), std::string::npos)
        << name << ": LCM must default to loopback only";
  }
}

TEST(AppConfigTest, TaskTablesOnlyNameTasksOfTheTable) {
  const std::string path = ::testing::TempDir() + "/tasks.toml";
  std::ofstream(path) << "[tasks.drive_gate]\ncpu = 1\n\n[tasks.lidar_driver]\npriority = 60\n";
  auto c = LoadAppConfig(path, TaskTable());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(path + ":5: unknown key 'tasks.lidar_driver.priority'"),
            std::string::npos)
      << c.status().message();
}

TEST(AppConfigTest, TableRowsAreValid) {
  for (const auto& spec : TaskTable()) EXPECT_TRUE(spec.Validate().ok()) << spec.name;
  for (const auto& ch : ChannelTable()) EXPECT_FALSE(ch.type.empty()) << ch.name;
}

}  // namespace
}  // namespace autopilot::app
