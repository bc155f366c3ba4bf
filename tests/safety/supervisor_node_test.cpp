// The safety_supervisor node driven through its channels: what it reads (the required channels'
// ages, MEGA_STATE, GNSS_FIX, POSE_ESTIMATE, DRIVE_COMMAND, the operator's e-stops and commands)
// and what it publishes (SAFETY_STATUS), on a virtual clock.

#include "autopilot/safety/supervisor_node.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::safety {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr core::DurationUs kStepUs = 10'000;             // the row's 100 Hz
constexpr std::int64_t kWallUs = 1'800'000'000'000'000;  // the operator's clock, unix us

class NodeRig {
 public:
  explicit NodeRig(bool with_key = false, std::vector<std::string> stopped = {})
      : registry_(clock_) {
    mega_ = &registry_.AddLatest<autopilot::mega_state_t>(
        {"MEGA_STATE", "autopilot.mega_state_t", 100.0, false});
    gnss_ = &registry_.AddLatest<autopilot::gnss_fix_t>(
        {"GNSS_FIX", "autopilot.gnss_fix_t", 5.0, false});
    pose_ = &registry_.AddLatest<autopilot::pose_estimate_t>(
        {"POSE_ESTIMATE", "autopilot.pose_estimate_t", 100.0, false});
    drive_ = &registry_.AddLatest<autopilot::drive_command_t>(
        {"DRIVE_COMMAND", "autopilot.drive_command_t", 50.0, false});
    estops_ = &registry_.AddFifo<autopilot::estop_t>(
        {"ESTOP_RECEIVED", "autopilot.estop_t", 0.0, false}, 8);
    commands_ = &registry_.AddFifo<autopilot::operator_command_t>(
        {"OPERATOR_COMMAND_RECEIVED", "autopilot.operator_command_t", 0.0, false}, 8);
    status_ = &registry_.AddLatest<autopilot::safety_status_t>(
        {"SAFETY_STATUS", "autopilot.safety_status_t", 100.0, false});
    SupervisorOptions options;
    options.auto_arm = true;
    SupervisorNodeChannels c;
    c.required = {mega_, gnss_};
    c.mega_state = mega_;
    c.gnss_fix = gnss_;
    c.pose = pose_;
    c.drive_command = drive_;
    c.estops = estops_;
    c.commands = commands_;
    c.status = status_;
    std::optional<CommandAuthenticator> auth;
    if (with_key) auth.emplace(CommandAuthenticator::Create({}, Key()).value());
    SupervisorNodeHooks hooks;
    hooks.stopped_tasks = [stopped] { return stopped; };
    hooks.on_goal = [this](const std::string& goal) {
      goals_.push_back(goal);
      return "goal accepted: " + goal;
    };
    hooks.on_pose = [this](const std::string& where) {
      poses_.push_back(where);
      return "pose accepted: " + where;
    };
    hooks.wall_clock_us = [](std::int64_t) { return kWallUs; };
    node_ = SupervisorNode::Create(options, std::move(auth), c, hooks).value();
  }

  static HmacKey Key() { return HmacKey::FromHex(std::string(64, 'a')).value(); }

  // Healthy inputs published now, then one step of the node; the status it published.
  autopilot::safety_status_t Step() {
    clock_.AdvanceTo(clock_.NowUs() + kStepUs);
    autopilot::mega_state_t m{};
    m.hello_received = true;
    m.protocol_version = 1;
    m.firmware_version = "0.1.0";
    m.firmware_state = 1;  // armed
    m.battery_main_v = static_cast<float>(battery_v);
    mega_->Publish(clock_.NowUs(), m);
    if (clock_.NowUs() % 200'000 == 0 || !gnss_->Latest()) {
      autopilot::gnss_fix_t g{};
      g.has_fix = true;
      g.quality = 1;
      g.sats_used = 12;
      g.hdop = 0.8f;
      gnss_->Publish(clock_.NowUs(), g);
    }
    autopilot::pose_estimate_t e{};
    e.converged = true;
    e.position_initialised = true;
    e.heading_initialised = true;
    e.position_std_m = 0.3f;
    e.status = "ok";
    pose_->Publish(clock_.NowUs(), e);
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    node_->Step(ctx);
    return status_->Latest()->payload;
  }
  autopilot::safety_status_t StepFor(double seconds) {
    autopilot::safety_status_t s{};
    for (int i = 0; i < static_cast<int>(seconds * 100); ++i) s = Step();
    return s;
  }

  void Estop(bool engage) {
    autopilot::estop_t e{};
    e.engage = engage;
    e.source = "laptop";
    estops_->Publish(clock_.NowUs(), e);
  }
  void Command(const std::string& command, const std::string& argument, std::int64_t counter,
               bool sign) {
    OperatorCommand c{command, argument, counter, kWallUs, ""};
    if (sign) c.hmac = SignCommand(Key(), c);
    autopilot::operator_command_t m{};
    m.command = c.command;
    m.argument = c.argument;
    m.counter = c.counter;
    m.time_us = c.time_us;
    m.hmac = c.hmac;
    commands_->Publish(clock_.NowUs(), m);
  }

  double battery_v = 25.0;
  std::vector<std::string> goals_;
  std::vector<std::string> poses_;

 private:
  core::VirtualClock clock_{0};
  core::ChannelRegistry registry_;
  core::LatestChannel<autopilot::mega_state_t>* mega_ = nullptr;
  core::LatestChannel<autopilot::gnss_fix_t>* gnss_ = nullptr;
  core::LatestChannel<autopilot::pose_estimate_t>* pose_ = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* drive_ = nullptr;
  core::FifoChannel<autopilot::estop_t>* estops_ = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands_ = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* status_ = nullptr;
  std::unique_ptr<SupervisorNode> node_;
};

TEST(SupervisorNodeTest, HealthyChannelsArmAndAllowDriving) {
  NodeRig rig;
  const auto s = rig.StepFor(3.0);
  EXPECT_TRUE(s.drive_allowed) << s.reason;
  EXPECT_TRUE(s.armed);
  EXPECT_TRUE(s.ready);
  EXPECT_EQ(s.num_faults, 0);
  EXPECT_GT(s.speed_limit_mps, 0.0f);
}

TEST(SupervisorNodeTest, AMissingRequiredChannelIsAFaultWithAReason) {
  core::VirtualClock clock(0);
  core::ChannelRegistry registry(clock);
  auto& mega = registry.AddLatest<autopilot::mega_state_t>(
      {"MEGA_STATE", "autopilot.mega_state_t", 100.0, false});
  auto& estops = registry.AddFifo<autopilot::estop_t>({"E", "autopilot.estop_t", 0.0, false}, 4);
  auto& commands = registry.AddFifo<autopilot::operator_command_t>(
      {"C", "autopilot.operator_command_t", 0.0, false}, 4);
  auto& status = registry.AddLatest<autopilot::safety_status_t>(
      {"SAFETY_STATUS", "autopilot.safety_status_t", 100.0, false});
  SupervisorNodeChannels c;
  c.required = {&mega};
  c.mega_state = &mega;
  c.estops = &estops;
  c.commands = &commands;
  c.status = &status;
  auto node = SupervisorNode::Create({}, std::nullopt, c).value();
  core::TaskContext ctx;
  ctx.now_us = 100'000;
  clock.AdvanceTo(ctx.now_us);
  node->Step(ctx);
  const auto s = status.Latest()->payload;
  EXPECT_FALSE(s.drive_allowed);
  EXPECT_THAT(s.failing, Contains(HasSubstr("MEGA_STATE")));
  EXPECT_THAT(s.faults, Contains("LINK_LOSS"));
  // Without its output channels the node refuses to exist.
  c.status = nullptr;
  EXPECT_FALSE(SupervisorNode::Create({}, std::nullopt, c).ok());
}

TEST(SupervisorNodeTest, TheEstopOnItsChannelStopsAndNamesWhoEngagedIt) {
  NodeRig rig(/*with_key=*/true);
  ASSERT_TRUE(rig.StepFor(3.0).drive_allowed);
  rig.Estop(true);
  const auto s = rig.Step();
  EXPECT_FALSE(s.drive_allowed);
  EXPECT_THAT(s.faults, Contains("ESTOP"));
  EXPECT_THAT(s.reason, HasSubstr("laptop"));
  // Released, the stop stays latched until an authenticated resume.
  rig.Estop(false);
  EXPECT_FALSE(rig.StepFor(0.5).drive_allowed);
  rig.Command("resume", "", 1, /*sign=*/true);
  const auto after = rig.StepFor(1.0);
  EXPECT_THAT(after.faults, Not(Contains("ESTOP")));
  EXPECT_TRUE(after.drive_allowed) << after.reason;
}

TEST(SupervisorNodeTest, CommandsAreHonouredOnlyWhenSigned) {
  NodeRig without_key;
  without_key.StepFor(0.1);
  without_key.Command("goal", "Main Building", 1, true);
  const auto r = without_key.Step();
  EXPECT_EQ(r.commands_rejected, 1);
  EXPECT_THAT(r.last_command_result, HasSubstr("no operator key"));
  EXPECT_TRUE(without_key.goals_.empty());

  NodeRig rig(/*with_key=*/true);
  rig.StepFor(0.1);
  rig.Command("goal", "Main Building", 1, /*sign=*/false);
  EXPECT_EQ(rig.Step().commands_rejected, 1);
  rig.Command("goal", "Main Building", 2, /*sign=*/true);
  const auto s = rig.Step();
  EXPECT_EQ(s.commands_accepted, 1);
  EXPECT_EQ(s.last_command_result, "goal accepted: Main Building");
  EXPECT_EQ(rig.goals_, std::vector<std::string>{"Main Building"});
  // The same signed command again is a replay.
  rig.Command("goal", "Main Building", 2, true);
  EXPECT_THAT(rig.Step().last_command_result, HasSubstr("replayed"));
  // Where the robot stands goes to navigation the same way, signed only.
  rig.Command("pose", "Main Gate", 3, /*sign=*/false);
  EXPECT_EQ(rig.Step().commands_rejected, 3);  // the unsigned goal, the replay, this
  rig.Command("pose", "Main Gate", 4, /*sign=*/true);
  EXPECT_EQ(rig.Step().last_command_result, "pose accepted: Main Gate");
  EXPECT_EQ(rig.poses_, std::vector<std::string>{"Main Gate"});
  EXPECT_EQ(rig.goals_, std::vector<std::string>{"Main Building"});
}

TEST(SupervisorNodeTest, AStoppedTaskOfTheRunnerIsAFault) {
  NodeRig rig(false, {"lidar_driver"});
  const auto s = rig.StepFor(1.0);
  EXPECT_FALSE(s.drive_allowed);
  EXPECT_THAT(s.faults, Contains("TASK_STOPPED"));
  EXPECT_THAT(s.reason, HasSubstr("lidar_driver"));
}

TEST(SupervisorNodeTest, ALowBatteryAsksForTheReturnToStart) {
  NodeRig rig;
  ASSERT_TRUE(rig.StepFor(3.0).drive_allowed);
  rig.battery_v = 21.3;                            // below battery_low_v 21.6, above critical 21.0
  EXPECT_FALSE(rig.StepFor(1.0).return_to_start);  // raised after 5 s
  const auto s = rig.StepFor(5.0);
  EXPECT_TRUE(s.return_to_start);
  EXPECT_EQ(s.return_fault, "BATTERY_LOW");
  EXPECT_THAT(s.faults, Contains("BATTERY_LOW"));
}

}  // namespace
}  // namespace autopilot::safety
