// The fleet row driven through its channels: VDA 5050 messages in through its transport, the
// robot's channels (POSE_ESTIMATE, MISSION_STATE, SAFETY_STATUS, MEGA_STATE) as the other tasks
// publish them; out: signed commands and e-stops on the operator channels, state, connection and
// factsheet on the transport. Virtual clock, 10 Hz steps.

#include "autopilot/fleet/fleet_node.hpp"

#include <gtest/gtest.h>
#include <json/json.h>

#include <deque>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::fleet {
namespace {

constexpr std::int64_t kWallUs = 1'800'000'000'000'000;

safety::HmacKey Key() { return safety::HmacKey::FromHex(std::string(64, 'b')).value(); }

class Rig {
 public:
  explicit Rig(bool with_key = true) : registry_(clock_) {
    pose_ = &registry_.AddLatest<autopilot::pose_estimate_t>(
        {"POSE_ESTIMATE", "autopilot.pose_estimate_t", 100.0, false});
    mission_ = &registry_.AddLatest<autopilot::mission_state_t>(
        {"MISSION_STATE", "autopilot.mission_state_t", 10.0, false});
    safety_ = &registry_.AddLatest<autopilot::safety_status_t>(
        {"SAFETY_STATUS", "autopilot.safety_status_t", 100.0, false});
    mega_ = &registry_.AddLatest<autopilot::mega_state_t>(
        {"MEGA_STATE", "autopilot.mega_state_t", 100.0, false});
    estops_ = &registry_.AddFifo<autopilot::estop_t>(
        {"ESTOP_RECEIVED", "autopilot.estop_t", 0.0, false}, 8);
    commands_ = &registry_.AddFifo<autopilot::operator_command_t>(
        {"OPERATOR_COMMAND_RECEIVED", "autopilot.operator_command_t", 0.0, false}, 8);
    FleetNodeOptions o;
    o.identity.serial_number = "robot-1";
    o.map_id = "campus";
    FleetNodeChannels c{pose_, mission_, safety_, mega_, estops_, commands_};
    FleetTransport t;
    t.publish = [this](MqttMessage m) {
      sent_.push_back(std::move(m));
      return true;
    };
    t.take = [this] {
      std::vector<MqttMessage> out(inbox_.begin(), inbox_.end());
      inbox_.clear();
      return out;
    };
    t.sessions = [this] { return sessions_; };
    TargetOf target_of = [](const Node& n) -> GoalTarget {
      if (n.position) return {"39.1,-96.6", ""};
      if (n.node_id == "Atlantis") return {"", "unknown place"};
      return {n.node_id, ""};
    };
    std::optional<safety::HmacKey> key;
    if (with_key) key = Key();
    node_ = FleetNode::Create(o, key, c, std::move(t), std::move(target_of),
                              [] { return kWallUs; })
                .value();
    autopilot::pose_estimate_t p{};
    p.position_initialised = p.converged = true;
    p.x_m = 10.0;
    p.y_m = 20.0;
    pose_->Publish(0, p);
  }

  void Step() {
    clock_.AdvanceTo(clock_.NowUs() + 100'000);
    core::TaskContext ctx;
    ctx.now_us = clock_.NowUs();
    node_->Step(ctx);
  }
  void Receive(const std::string& topic, const std::string& payload) {
    inbox_.push_back({"uagv/v2/Autopilot/robot-1/" + topic, payload, 0, false});
  }
  void Safety(bool allowed, const std::vector<std::string>& faults,
              const std::vector<std::string>& failing) {
    autopilot::safety_status_t s{};
    s.drive_allowed = allowed;
    s.armed = true;
    s.faults = faults;
    s.num_faults = static_cast<std::int32_t>(faults.size());
    s.failing = failing;
    s.num_checks = static_cast<std::int32_t>(failing.size());
    safety_->Publish(clock_.NowUs(), s);
  }
  void Mission(const std::string& state, const std::string& goal, std::int64_t goal_id) {
    autopilot::mission_state_t m{};
    m.state = state;
    m.goal = goal;
    m.goal_id = goal_id;
    mission_->Publish(clock_.NowUs(), m);
  }
  // The newest message on `topic`, parsed.
  Json::Value Last(const std::string& topic) const {
    for (auto it = sent_.rbegin(); it != sent_.rend(); ++it) {
      if (it->topic == "uagv/v2/Autopilot/robot-1/" + topic) {
        Json::Value v;
        std::istringstream(it->payload) >> v;
        return v;
      }
    }
    return Json::Value();
  }
  // Every command signed since the last call, checked as the supervisor checks them.
  std::vector<std::string> Commands() {
    std::vector<std::string> out;
    while (const auto c = commands_->Pop()) {
      const auto& m = c->payload;
      const auto d = auth_.Check({m.command, m.argument, m.counter, m.time_us, m.hmac}, kWallUs);
      EXPECT_TRUE(d.accepted) << m.command << ": " << d.reason;
      out.push_back(m.argument.empty() ? m.command : m.command + " " + m.argument);
    }
    return out;
  }
  std::string Order(const std::string& id, int update, const std::vector<std::string>& places,
                    const std::string& serial = "robot-1") const {
    fleet::Order o;
    o.order_id = id;
    o.order_update_id = update;
    Node here;
    here.node_id = "here";
    here.position = NodePosition{10.5, 20.0, std::nullopt, "campus", 0.0};
    o.nodes.push_back(here);
    for (std::size_t i = 0; i < places.size(); ++i) {
      Node n;
      n.node_id = places[i];
      n.sequence_id = 2 * static_cast<std::int64_t>(i + 1);
      Edge e;
      e.edge_id = "e" + std::to_string(i);
      e.sequence_id = n.sequence_id - 1;
      e.start_node_id = o.nodes.back().node_id;
      e.end_node_id = n.node_id;
      o.nodes.push_back(n);
      o.edges.push_back(e);
    }
    Identity to;
    to.serial_number = serial;
    return OrderJson(to, 1, kWallUs, o);
  }
  static std::string Actions(const std::vector<Action>& actions) {
    Identity id;
    id.serial_number = "robot-1";
    return InstantActionsJson(id, 1, kWallUs, actions);
  }

  std::int64_t sessions_ = 0;
  std::vector<MqttMessage> sent_;
  std::deque<MqttMessage> inbox_;
  core::FifoChannel<autopilot::estop_t>* estops_ = nullptr;
  std::unique_ptr<FleetNode> node_;

 private:
  core::VirtualClock clock_{1'000'000};
  core::ChannelRegistry registry_;
  core::LatestChannel<autopilot::pose_estimate_t>* pose_ = nullptr;
  core::LatestChannel<autopilot::mission_state_t>* mission_ = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* safety_ = nullptr;
  core::LatestChannel<autopilot::mega_state_t>* mega_ = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands_ = nullptr;
  safety::CommandAuthenticator auth_ = safety::CommandAuthenticator::Create({}, Key()).value();
};

bool HasError(const Json::Value& state, const std::string& type) {
  for (const Json::Value& e : state["errors"]) {
    if (e["errorType"].asString() == type) return true;
  }
  return false;
}

TEST(FleetNodeTest, EachNewSessionSaysOnlineWithTheFactsheetAndTheState) {
  Rig rig;
  rig.Step();
  EXPECT_TRUE(rig.sent_.empty() || rig.Last("connection").isNull());
  rig.sessions_ = 1;
  rig.sent_.clear();
  rig.Step();
  const Json::Value c = rig.Last("connection");
  EXPECT_EQ(c["connectionState"].asString(), "ONLINE");
  EXPECT_FALSE(rig.Last("factsheet").isNull());
  const Json::Value s = rig.Last("state");
  EXPECT_TRUE(s["agvPosition"]["positionInitialized"].asBool());
  EXPECT_DOUBLE_EQ(s["agvPosition"]["x"].asDouble(), 10.0);
  EXPECT_EQ(s["agvPosition"]["mapId"].asString(), "campus");
  bool retained = false;
  for (const MqttMessage& m : rig.sent_) retained |= m.topic.ends_with("/connection") && m.retain;
  EXPECT_TRUE(retained);
  rig.sessions_ = 2;  // a reconnect: said again
  rig.sent_.clear();
  rig.Step();
  EXPECT_EQ(rig.Last("connection")["connectionState"].asString(), "ONLINE");
}

TEST(FleetNodeTest, AnOrderIsDrivenNodeByNodeAsSignedGoals) {
  Rig rig;
  rig.Mission("idle", "", 0);
  rig.Receive("order", rig.Order("o-1", 0, {"Hale Library", "Main Building"}));
  rig.Step();
  EXPECT_EQ(rig.Commands(), std::vector<std::string>{"goal Hale Library"});
  Json::Value s = rig.Last("state");
  EXPECT_EQ(s["orderId"].asString(), "o-1");
  EXPECT_EQ(s["lastNodeId"].asString(), "here");
  EXPECT_EQ(s["nodeStates"].size(), 2u);
  // An arrival the mission reported before it took this goal is not this leg's.
  rig.Mission("arrived", "Hale Library", 0);
  rig.Step();
  EXPECT_EQ(rig.Last("state")["lastNodeId"].asString(), "here");
  rig.Mission("driving", "Hale Library", 1);
  rig.Step();
  rig.Mission("arrived", "Hale Library", 1);
  rig.Step();
  EXPECT_EQ(rig.Last("state")["lastNodeId"].asString(), "Hale Library");
  rig.Step();
  EXPECT_EQ(rig.Commands(), std::vector<std::string>{"goal Main Building"});
  rig.Mission("routing", "Main Building", 2);
  rig.Step();
  rig.Mission("arrived", "Main Building", 2);
  rig.Step();
  s = rig.Last("state");
  EXPECT_EQ(s["lastNodeId"].asString(), "Main Building");
  EXPECT_EQ(s["nodeStates"].size(), 0u);
  EXPECT_EQ(s["edgeStates"].size(), 0u);
  EXPECT_EQ(rig.node_->counters().orders_completed, 1);
  // The same order again (a resend): ignored, nothing driven twice.
  rig.Receive("order", rig.Order("o-1", 0, {"Hale Library", "Main Building"}));
  rig.Step();
  EXPECT_TRUE(rig.Commands().empty());
  EXPECT_EQ(rig.node_->counters().orders_repeated, 1);
}

TEST(FleetNodeTest, AFailedLegIsANavigationError) {
  Rig rig;
  rig.Receive("order", rig.Order("o-1", 0, {"Refectory"}));
  rig.Step();
  rig.Mission("driving", "Refectory", 1);
  rig.Step();
  rig.Mission("failed", "Refectory", 1);
  rig.Step();
  rig.Step();
  EXPECT_TRUE(HasError(rig.Last("state"), "navigationError"));
}

TEST(FleetNodeTest, RefusedMessagesAreCountedWithTheirErrors) {
  Rig rig;
  rig.Receive("order", "{");
  rig.Receive("order", rig.Order("o-2", 0, {"Atlantis"}));
  rig.Receive("order", rig.Order("o-3", 0, {"Refectory"}, "robot-2"));
  rig.Step();
  const Json::Value s = rig.Last("state");
  EXPECT_TRUE(HasError(s, "validationError"));
  EXPECT_TRUE(HasError(s, "orderError"));
  EXPECT_EQ(rig.node_->counters().orders_rejected, 3);
  EXPECT_EQ(rig.node_->counters().messages_refused, 2);
  EXPECT_TRUE(rig.Commands().empty());
  EXPECT_EQ(s["orderId"].asString(), "");
}

TEST(FleetNodeTest, PauseCancelAndTheEstop) {
  Rig rig;
  rig.Receive("order", rig.Order("o-1", 0, {"Refectory"}));
  rig.Step();
  rig.Commands();
  rig.Receive("instantActions", Rig::Actions({{"startPause", "a1", "HARD", {}}}));
  rig.Step();
  EXPECT_EQ(rig.Commands(), std::vector<std::string>{"pause"});
  EXPECT_TRUE(rig.Last("state")["paused"].asBool());
  rig.Receive("instantActions", Rig::Actions({{"stopPause", "a2", "HARD", {}},
                                              {"cancelOrder", "a3", "HARD", {}}}));
  rig.Step();
  EXPECT_EQ(rig.Commands(), (std::vector<std::string>{"unpause", "cancel"}));
  Json::Value s = rig.Last("state");
  EXPECT_FALSE(s["paused"].asBool());
  EXPECT_EQ(s["nodeStates"].size(), 0u);
  EXPECT_EQ(s["orderId"].asString(), "o-1");  // kept after a cancel
  // A second cancel has nothing to cancel.
  rig.Receive("instantActions", Rig::Actions({{"cancelOrder", "a4", "HARD", {}}}));
  rig.Step();
  s = rig.Last("state");
  EXPECT_TRUE(HasError(s, "noOrderToCancel"));
  EXPECT_EQ(s["actionStates"][s["actionStates"].size() - 1]["actionStatus"].asString(), "FAILED");
  // The e-stop: engaged at once; the fleet releases its own, and never resumes the STOP.
  rig.Receive("instantActions", Rig::Actions({{"eStop", "a5", "HARD", {}}}));
  rig.Step();
  auto e = rig.estops_->Pop();
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->payload.engage);
  EXPECT_EQ(e->payload.source, "fleet");
  rig.Safety(false, {"ESTOP"}, {"e-stop engaged by fleet"});
  rig.Step();
  EXPECT_EQ(rig.Last("state")["safetyState"]["eStop"].asString(), "REMOTE");
  rig.Receive("instantActions", Rig::Actions({{"eStop", "a6", "HARD", {{"engage", "false"}}}}));
  rig.Step();
  e = rig.estops_->Pop();
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->payload.engage);
  EXPECT_TRUE(rig.Commands().empty());
}

TEST(FleetNodeTest, TheFleetNeverReleasesAnotherOnesEstop) {
  Rig rig;
  rig.Receive("instantActions", Rig::Actions({{"eStop", "a1", "HARD", {}}}));
  rig.Step();
  ASSERT_TRUE(rig.estops_->Pop());
  // The web console's stop came after the fleet's: the latch is theirs now.
  rig.Safety(false, {"ESTOP"}, {"e-stop engaged by web"});
  rig.Receive("instantActions", Rig::Actions({{"eStop", "a2", "HARD", {{"engage", "false"}}}}));
  rig.Step();
  EXPECT_FALSE(rig.estops_->Pop());
  const Json::Value s = rig.Last("state");
  EXPECT_EQ(s["safetyState"]["eStop"].asString(), "REMOTE");
  EXPECT_EQ(s["actionStates"][s["actionStates"].size() - 1]["actionStatus"].asString(), "FAILED");
}

TEST(FleetNodeTest, ALegWaitsWhileTheRobotMayNotDriveAndFailsWhenReplaced) {
  Rig rig;
  rig.Safety(false, {"EKF_UNHEALTHY"}, {"EKF not converged"});
  rig.Receive("order", rig.Order("o-1", 0, {"Refectory", "Main Building"}));
  rig.Step();
  EXPECT_EQ(rig.Commands(), std::vector<std::string>{"goal Refectory"});
  for (int i = 0; i < 150; ++i) rig.Step();  // 15 s: held, not "not taken"
  EXPECT_FALSE(HasError(rig.Last("state"), "navigationError"));
  rig.Safety(true, {}, {});
  rig.Mission("driving", "Refectory", 1);
  rig.Step();
  // An operator's goal from elsewhere replaces the leg's: the order says it failed.
  rig.Mission("routing", "Hale Library", 2);
  rig.Step();
  rig.Step();
  EXPECT_TRUE(HasError(rig.Last("state"), "navigationError"));
  // The master's update keeps that error: the leg is not silently forgotten.
  rig.Receive("order", rig.Order("o-1", 1, {"Refectory", "Main Building"}));
  rig.Step();
  EXPECT_TRUE(HasError(rig.Last("state"), "navigationError"));
}

TEST(FleetNodeTest, APausedRobotSendsNoNextLeg) {
  Rig rig;
  rig.Receive("order", rig.Order("o-1", 0, {"Refectory", "Main Building"}));
  rig.Step();
  rig.Commands();
  rig.Mission("driving", "Refectory", 1);
  rig.Step();
  rig.Receive("instantActions", Rig::Actions({{"startPause", "p1", "HARD", {}}}));
  rig.Step();
  EXPECT_EQ(rig.Commands(), std::vector<std::string>{"pause"});
  rig.Mission("arrived", "Refectory", 1);
  for (int i = 0; i < 5; ++i) rig.Step();
  EXPECT_EQ(rig.Last("state")["lastNodeId"].asString(), "Refectory");
  EXPECT_TRUE(rig.Commands().empty());  // Main Building waits for stopPause
  rig.Receive("instantActions", Rig::Actions({{"stopPause", "p2", "HARD", {}}}));
  rig.Step();
  rig.Step();
  EXPECT_EQ(rig.Commands(), (std::vector<std::string>{"unpause", "goal Main Building"}));
}

TEST(FleetNodeTest, TheEstopIsTakenEvenWithoutAKeyOrAValidHeader) {
  Rig rig(/*with_key=*/false);
  Identity other;
  other.serial_number = "robot-7";
  rig.Receive("instantActions",
              InstantActionsJson(other, 1, kWallUs, {{"eStop", "a1", "HARD", {}}}));
  rig.Receive("order", rig.Order("o-1", 0, {"Refectory"}));
  rig.Step();
  const auto e = rig.estops_->Pop();
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->payload.engage);
  const Json::Value s = rig.Last("state");
  EXPECT_TRUE(HasError(s, "validationError"));  // the rest of that message: another vehicle's
  EXPECT_TRUE(HasError(s, "orderError"));       // no key: no order can be signed
  EXPECT_TRUE(rig.Commands().empty());
}

}  // namespace
}  // namespace autopilot::fleet
