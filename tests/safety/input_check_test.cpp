#include "autopilot/safety/input_check.hpp"

#include <gtest/gtest.h>

namespace autopilot::safety {
namespace {

TEST(InputCheckTest, EachFailingInputIsNamedInWords) {
  InputCheckOptions o;
  const core::TimeUs now = 10'000'000;
  const std::vector<InputHealth> inputs = {
      {"SCAN", 7.0, now - 100'000, true},         // fresh (3 periods = 0.43 s)
      {"IMU", 100.0, now - 800'000, true},        // stale
      {"GNSS_FIX", 5.0, -1, false},               // never
      {"MEGA_STATE", 100.0, now - 5'000, false},  // invalid
  };
  const Verdict v = CheckInputs(o, inputs, now);
  EXPECT_FALSE(v.allowed);
  ASSERT_EQ(v.failing.size(), 3u);
  EXPECT_EQ(v.failing[0], "IMU silent for 0.80 s (nominal 100.0 Hz)");
  EXPECT_EQ(v.failing[1], "GNSS_FIX never published");
  EXPECT_EQ(v.failing[2], "MEGA_STATE invalid");
  EXPECT_EQ(v.reason, v.failing[0]);
}

TEST(InputCheckTest, AllFreshAndValidAllows) {
  const Verdict v = CheckInputs(InputCheckOptions{},
                                {{"SCAN", 7.0, 990'000, true}, {"EVENT", 0.0, 0, true}}, 1'000'000);
  EXPECT_TRUE(v.allowed);
  EXPECT_EQ(v.reason, "");
}

TEST(InputCheckTest, GathersFromTheRegistryAndRejectsUnknownNames) {
  core::VirtualClock clock(500);
  core::ChannelRegistry registry(clock);
  auto& scan = registry.AddLatest<int>({"SCAN", "int", 7.0, false});
  scan.Publish(400, 1, /*valid=*/false);
  auto got = GatherInputs(registry, {"SCAN"});
  ASSERT_TRUE(got.ok());
  EXPECT_EQ((*got)[0].last_publish_us, 500);
  EXPECT_FALSE((*got)[0].last_valid);
  EXPECT_DOUBLE_EQ((*got)[0].nominal_rate_hz, 7.0);
  auto bad = GatherInputs(registry, {"SCAN", "LIDAR"});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("'LIDAR'"), std::string::npos);
}

}  // namespace
}  // namespace autopilot::safety
