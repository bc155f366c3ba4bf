// The drive_gate node driven through its channels: CONTROL_COMMAND and SAFETY_STATUS in,
// DRIVE_COMMAND out, on a virtual clock.

#include "autopilot/control/drive_gate_node.hpp"

#include <gtest/gtest.h>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::control {
namespace {

class GateRig {
 public:
  GateRig() : registry_(clock_) {
    control_ = &registry_.AddLatest<autopilot::drive_command_t>(
        {"CONTROL_COMMAND", "autopilot.drive_command_t", 50.0, false});
    safety_ = &registry_.AddLatest<autopilot::safety_status_t>(
        {"SAFETY_STATUS", "autopilot.safety_status_t", 100.0, false});
    drive_ = &registry_.AddLatest<autopilot::drive_command_t>(
        {"DRIVE_COMMAND", "autopilot.drive_command_t", 50.0, false});
    node_ = DriveGateNode::Create({}, {control_, safety_, drive_}).value();
  }
  void At(double t_s) { clock_.AdvanceTo(core::FromSeconds(t_s)); }
  void Request(float speed, float steering) {
    autopilot::drive_command_t c{};
    c.enabled = true;
    c.speed_mps = speed;
    c.steering_rad = steering;
    control_->Publish(clock_.NowUs(), c);
  }
  void Verdict(bool allowed, float limit = 1.5f) {
    autopilot::safety_status_t s{};
    s.drive_allowed = allowed;
    s.speed_limit_mps = limit;
    s.reason = allowed ? "" : "lidar lost";
    safety_->Publish(clock_.NowUs(), s);
  }
  autopilot::drive_command_t Step() {
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    node_->Step(ctx);
    return drive_->Latest()->payload;
  }
  DriveGateNode& node() { return *node_; }

 private:
  core::VirtualClock clock_{0};
  core::ChannelRegistry registry_;
  core::LatestChannel<autopilot::drive_command_t>* control_ = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* safety_ = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* drive_ = nullptr;
  std::unique_ptr<DriveGateNode> node_;
};

TEST(DriveGateNodeTest, PassesTheRequestWhileTheSupervisorAllowsIt) {
  GateRig rig;
  rig.At(1.0);
  EXPECT_FALSE(rig.Step().enabled);  // nothing received yet: zero
  rig.Request(2.5f, 0.2f);
  rig.Verdict(true, 0.8f);
  const auto d = rig.Step();
  EXPECT_TRUE(d.enabled);
  EXPECT_FLOAT_EQ(d.speed_mps, 0.8f);  // the supervisor's limit
  EXPECT_FLOAT_EQ(d.steering_rad, 0.2f);
  EXPECT_EQ(d.reason, "");
}

TEST(DriveGateNodeTest, ARefusalOrAStaleInputCommandsZeroAndSaysWhy) {
  GateRig rig;
  rig.At(1.0);
  rig.Request(0.5f, 0.0f);
  rig.Verdict(false);
  auto d = rig.Step();
  EXPECT_FALSE(d.enabled);
  EXPECT_EQ(d.speed_mps, 0.0f);
  EXPECT_NE(d.reason.find("lidar lost"), std::string::npos) << d.reason;
  rig.Verdict(true);
  rig.At(1.06);  // the verdict is 60 ms old: stale (safety_timeout_s 0.05)
  d = rig.Step();
  EXPECT_FALSE(d.enabled);
  EXPECT_FALSE(d.reason.empty());
}

TEST(DriveGateNodeTest, StoppedItCommandsZeroForGood) {
  GateRig rig;
  rig.At(1.0);
  rig.Request(0.5f, 0.0f);
  rig.Verdict(true);
  ASSERT_TRUE(rig.Step().enabled);
  rig.node().Stop();
  rig.Request(0.5f, 0.0f);
  rig.Verdict(true);
  const auto d = rig.Step();
  EXPECT_FALSE(d.enabled);
  EXPECT_EQ(d.reason, "stopped");
  EXPECT_TRUE(rig.node().stopped());
}

TEST(DriveGateNodeTest, RefusesBadOptionsAndAMissingOutput) {
  DriveGateOptions bad;
  bad.max_speed_mps = -1.0;
  EXPECT_FALSE(DriveGateNode::Create(bad, {nullptr, nullptr, nullptr}).ok());
  EXPECT_FALSE(DriveGateNode::Create({}, {nullptr, nullptr, nullptr}).ok());
}

}  // namespace
}  // namespace autopilot::control
