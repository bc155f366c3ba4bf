#include "autopilot/core/config.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace autopilot::core {
namespace {

ConfigFile MustParse(const std::string& text) {
  auto f = ConfigFile::Parse(text, "robot.toml");
  EXPECT_TRUE(f.ok()) << f.status().message();
  return std::move(f).value();
}

struct Options {
  double max_speed_mps = 1.5;
  std::int64_t rate_hz = 10;
  bool enabled = false;
  std::string port = "/dev/ttyUSB0";
};

Status ReadAll(const ConfigFile& file, Options* o) {
  ConfigReader r(file);
  r.Read("control.max_speed_mps", &o->max_speed_mps, 0.0, 5.0);
  r.Read("control.rate_hz", &o->rate_hz, 1, 100);
  r.Read("control.enabled", &o->enabled);
  r.Read("lidar.port", &o->port);
  return r.Finish();
}

TEST(ConfigTest, ReadsValuesAndKeepsDefaultsOfAbsentKeys) {
  const ConfigFile f = MustParse("[control]\nmax_speed_mps = 1\nenabled = true\n");
  Options o;
  ASSERT_TRUE(ReadAll(f, &o).ok());
  EXPECT_DOUBLE_EQ(o.max_speed_mps, 1.0);  // an integer where a float is expected is fine
  EXPECT_TRUE(o.enabled);
  EXPECT_EQ(o.rate_hz, 10);
  EXPECT_EQ(o.port, "/dev/ttyUSB0");
}

TEST(ConfigTest, MisspeltKeyIsNamedWithFileLineAndSuggestion) {
  const ConfigFile f =
      MustParse("[control]\nmax_speed_mps = 1.0\n\n[lidar]\nprot = \"/dev/ttyUSB1\"\n");
  Options o;
  const Status s = ReadAll(f, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("robot.toml:5: unknown key 'lidar.prot' (did you mean 'lidar.port'?)"),
            std::string::npos)
      << s.message();
}

TEST(ConfigTest, UnknownKeyWithoutCloseMatchHasNoSuggestion) {
  const ConfigFile f = MustParse("[gnss]\nbaud = 9600\n");
  Options o;
  const Status s = ReadAll(f, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("robot.toml:2: unknown key 'gnss.baud'"), std::string::npos)
      << s.message();
  EXPECT_EQ(s.message().find("did you mean"), std::string::npos) << s.message();
}

TEST(ConfigTest, MistypedValueIsNamed) {
  const ConfigFile f = MustParse("[control]\nrate_hz = \"fast\"\nenabled = 1\n");
  Options o;
  const Status s = ReadAll(f, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("robot.toml:2: key 'control.rate_hz' must be an integer, got string"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("robot.toml:3: key 'control.enabled' must be a boolean, got integer"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(o.rate_hz, 10);  // left at its default
}

TEST(ConfigTest, OutOfRangeValueIsNamedWithTheRange) {
  const ConfigFile f = MustParse("# comment\n[control]\nmax_speed_mps = 7.5\nrate_hz = 0\n");
  Options o;
  const Status s = ReadAll(f, &o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(
      s.message().find("robot.toml:3: key 'control.max_speed_mps' = 7.5 is out of range [0, 5]"),
      std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("robot.toml:4: key 'control.rate_hz' = 0 is out of range [1, 100]"),
            std::string::npos)
      << s.message();
}

TEST(ConfigTest, NaNIsOutOfRange) {
  const ConfigFile f = MustParse("[control]\nmax_speed_mps = nan\n");
  Options o;
  EXPECT_FALSE(ReadAll(f, &o).ok());
  EXPECT_DOUBLE_EQ(o.max_speed_mps, 1.5);
}

TEST(ConfigTest, SyntaxErrorNamesFileLineAndColumn) {
  auto f = ConfigFile::Parse("[control]\nmax_speed_mps = = 1\n", "robot.toml");
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().message().rfind("robot.toml:2:", 0), 0u) << f.status().message();
}

TEST(ConfigTest, ChoicesAndStringLists) {
  const ConfigFile f =
      MustParse("mode = \"warp\"\nsources = [\"gnss\", \"icp\"]\nbad_list = [\"a\", 2]\n");
  ConfigReader r(f);
  std::string mode = "sim";
  r.ReadChoice("mode", &mode, {"sim", "run"});
  std::vector<std::string> sources;
  r.Read("sources", &sources);
  std::vector<std::string> bad;
  r.Read("bad_list", &bad);
  const Status s = r.Finish();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("robot.toml:1: key 'mode' = \"warp\" is not one of: sim, run"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("key 'bad_list' must be an array of strings"), std::string::npos)
      << s.message();
  EXPECT_EQ(mode, "sim");
  EXPECT_EQ(sources, (std::vector<std::string>{"gnss", "icp"}));
}

TEST(ConfigTest, MissingFileIsNotFound) {
  auto f = ConfigFile::Load("/nonexistent/robot.toml");
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kNotFound);
  EXPECT_NE(f.status().message().find("/nonexistent/robot.toml"), std::string::npos);
}

TEST(ConfigTest, LoadsFromDiskWithThePathInMessages) {
  const std::string path = testing::TempDir() + "/config_test.toml";
  std::ofstream(path) << "[control]\n\nrate_hz = 500\n";
  auto f = ConfigFile::Load(path);
  ASSERT_TRUE(f.ok());
  Options o;
  const Status s = ReadAll(*f, &o);
  EXPECT_NE(s.message().find(path + ":3: key 'control.rate_hz'"), std::string::npos) << s.message();
}

// An overlay names only what differs: its values replace the base's, table by table, the base's
// other keys stay; a message names the file and line the key came from; a path key is resolved
// against the folder of the file that set it.
TEST(ConfigTest, AnOverlayReplacesWhatItNamesAndKeepsTheRest) {
  const std::string dir =
      (std::filesystem::path(testing::TempDir()) / "overlay_test").lexically_normal().string();
  std::filesystem::create_directories(dir + "/base");
  std::ofstream(dir + "/base/robot.toml") << "[control]\nmax_speed_mps = 1.0\nrate_hz = "
                                             "20\nenabled = true\n[lidar]\nport = \"/dev/x\"\n";
  std::ofstream(dir + "/sim.toml") << "overlay_of = \"base/robot.toml\"\n[control]\nrate_hz = 50\n";
  auto f = ConfigFile::Load(dir + "/sim.toml");
  ASSERT_TRUE(f.ok()) << f.status().message();
  Options o;
  ASSERT_TRUE(ReadAll(*f, &o).ok());
  EXPECT_EQ(o.rate_hz, 50);                // the overlay's
  EXPECT_DOUBLE_EQ(o.max_speed_mps, 1.0);  // the base's, the rest of its table
  EXPECT_TRUE(o.enabled);
  EXPECT_EQ(o.port, "/dev/x");
  ConfigReader r(*f);
  EXPECT_EQ(r.FileOf("control.rate_hz"), dir + "/sim.toml");
  EXPECT_EQ(r.FileOf("lidar.port"), dir + "/base/robot.toml");
  EXPECT_EQ(r.FileOf("control.absent"), dir + "/sim.toml");

  // An error in either file names that file and line.
  std::ofstream(dir + "/base/robot.toml") << "[control]\n\nrate_hz = 500\n";
  std::ofstream(dir + "/sim.toml") << "overlay_of = \"base/robot.toml\"\n[control]\nspeeed = 1\n";
  auto bad = ConfigFile::Load(dir + "/sim.toml");
  ASSERT_TRUE(bad.ok()) << bad.status().message();
  const Status s = ReadAll(*bad, &o);
  EXPECT_NE(s.message().find(dir + "/base/robot.toml:3: key 'control.rate_hz' = 500"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find(dir + "/sim.toml:3: unknown key 'control.speeed'"), std::string::npos)
      << s.message();
}

TEST(ConfigTest, AMissingOrCircularOverlayIsRefusedWithTheChain) {
  const std::string dir = testing::TempDir() + "/overlay_bad";
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/a.toml") << "overlay_of = \"missing.toml\"\n";
  auto missing = ConfigFile::Load(dir + "/a.toml");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find(dir + "/a.toml: overlay_of = \"missing.toml\""),
            std::string::npos)
      << missing.status().message();
  std::ofstream(dir + "/a.toml") << "overlay_of = \"b.toml\"\n";
  std::ofstream(dir + "/b.toml") << "overlay_of = \"a.toml\"\n";
  auto cycle = ConfigFile::Load(dir + "/a.toml");
  ASSERT_FALSE(cycle.ok());
  EXPECT_NE(cycle.status().message().find("a cycle?"), std::string::npos)
      << cycle.status().message();
  std::ofstream(dir + "/a.toml") << "overlay_of = 3\n";
  auto typed = ConfigFile::Load(dir + "/a.toml");
  ASSERT_FALSE(typed.ok());
  EXPECT_NE(typed.status().message().find(":1: key 'overlay_of' must be a string"),
            std::string::npos)
      << typed.status().message();
}

}  // namespace
}  // namespace autopilot::core
