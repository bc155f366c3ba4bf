#include "app_config.hpp"

#include <gtest/gtest.h>

#include <fstream>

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

TEST(AppConfigTest, TableRowsAreValid) {
  for (const auto& row : TaskTable()) EXPECT_TRUE(row.spec.Validate().ok()) << row.spec.name;
  for (const auto& ch : ChannelTable()) EXPECT_FALSE(ch.type.empty()) << ch.name;
}

}  // namespace
}  // namespace autopilot::app
