#pragma once
// The fleet row of the task table (`[fleet]`): the robot as a VDA 5050 2.1 vehicle. Each step
// takes what the MQTT link received (order, instantActions), executes orders node by node as
// goals signed with the operator key into OPERATOR_COMMAND (so an order passes the same
// supervisor as any local goal), and publishes state (every state_period_s and on change),
// visualization, and, at each new broker session, connection ONLINE and the factsheet
// (retained). It reads POSE_ESTIMATE, MISSION_STATE, SAFETY_STATUS and MEGA_STATE, all latest
// and each may be absent.
//
// Instant actions: cancelOrder (the mission's cancel; FAILED with "noOrderToCancel" without an
// order), startPause / stopPause (the supervisor's pause, signed), stateRequest,
// factsheetRequest, and the vendor action eStop (actionParameters engage = true | false): it
// engages the e-stop on ESTOP_RECEIVED like any e-stop, whatever the rest of the message; a
// release needs the signed resume, which the fleet link sends after engage = false.
// A message whose header names another vehicle or protocol major version is refused
// (validationError) and counted; so are malformed ones.
// The network is the transport's: Publish() never blocks (the link's bounded outbox).
// Thread-safety: Step from the fleet task only; counters() from any thread.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/fleet/mqtt_link.hpp"
#include "autopilot/fleet/order_executor.hpp"
#include "autopilot/fleet/vda5050.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/mission_state_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/safety_status_t.hpp"

namespace autopilot::fleet {

struct FleetNodeOptions {
  Identity identity;
  std::string map_id;             // the site's name: agvPosition.mapId and nodePosition.mapId
  double state_period_s = 1.0;    // state without a change, (0, 60]
  double visualization_period_s = 0.5;  // 0 = none
  double battery_empty_v = 21.0;  // 0 % (the supervisor's critical voltage)
  double battery_full_v = 25.2;   // 100 %
  double goal_taken_timeout_s = 10.0;  // a goal the mission has not taken by then is an error
  VehicleDescription vehicle;
};

// What the node needs of the network: the MQTT link, or anything that queues the same way.
struct FleetTransport {
  std::function<bool(MqttMessage)> publish;
  std::function<std::vector<MqttMessage>()> take;
  std::function<std::int64_t()> sessions;  // broker sessions established so far
};

// A node's target as a goal argument ("lat,lon" or a place's name), or why it has none.
struct GoalTarget {
  std::string argument;
  std::string error;  // "" when usable
};
using TargetOf = std::function<GoalTarget(const Node&)>;

struct FleetNodeChannels {
  const core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  const core::LatestChannel<autopilot::mission_state_t>* mission = nullptr;
  const core::LatestChannel<autopilot::safety_status_t>* safety = nullptr;
  const core::LatestChannel<autopilot::mega_state_t>* mega = nullptr;
  core::FifoChannel<autopilot::estop_t>* estops = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands = nullptr;
};

struct FleetCounters {
  std::int64_t orders_accepted = 0;
  std::int64_t orders_updated = 0;
  std::int64_t orders_repeated = 0;   // the same orderId and orderUpdateId again: ignored
  std::int64_t orders_rejected = 0;   // each with its error in state
  std::int64_t orders_completed = 0;
  std::int64_t instant_actions = 0;
  std::int64_t messages_refused = 0;  // malformed, or for another vehicle
  std::int64_t goals_sent = 0;
  std::int64_t states_published = 0;
};

class FleetNode {
 public:
  // InvalidArgument without the operator channels, a transport or an identity. Without a key
  // every order is refused (orderError: no operator key), but the e-stop is taken.
  static core::StatusOr<std::unique_ptr<FleetNode>> Create(
      const FleetNodeOptions& options, std::optional<safety::HmacKey> key,
      FleetNodeChannels channels, FleetTransport transport, TargetOf target_of,
      std::function<std::int64_t()> wall_clock_us);

  void Step(core::TaskContext& ctx);
  FleetCounters counters() const;
  // The connection message for a graceful stop (OFFLINE), and the last will (CONNECTIONBROKEN).
  std::string ConnectionMessage(std::string_view state);

 private:
  FleetNode() = default;
  void Handle(const MqttMessage& m, core::TimeUs now_us);
  void HandleOrder(const std::string& payload, core::TimeUs now_us);
  void HandleInstantActions(const std::string& payload, core::TimeUs now_us);
  void Sign(const std::string& command, const std::string& argument, core::TimeUs now_us);
  void Drive(core::TimeUs now_us);
  RobotState Snapshot() const;
  void PublishState(core::TimeUs now_us);
  void Refuse(Error e);
  void PublishRetained(const std::string& topic, std::string payload);

  FleetNodeOptions options_;
  std::optional<safety::HmacKey> key_;
  FleetNodeChannels channels_;
  FleetTransport transport_;
  TargetOf target_of_;
  std::function<std::int64_t()> wall_clock_us_;

  OrderExecutor executor_;
  // The node the mission drives to: its goal argument, when it was sent, whether the mission
  // has taken it (routing or driving towards it).
  struct Leg {
    std::int64_t sequence_id = 0;
    std::string node_id;
    std::string argument;
    core::TimeUs sent_us = 0;
    bool taken = false;
    bool failed = false;
    std::int64_t goal_id_at_send = 0;  // MISSION_STATE's goal_id then: a later one is ours
  };
  std::optional<Leg> leg_;
  std::vector<Error> errors_;
  std::vector<ActionState> action_states_;
  bool paused_ = false;
  bool fleet_estop_ = false;
  std::int64_t sessions_seen_ = 0;
  std::int64_t counter_ = 0;
  std::int64_t header_state_ = 0, header_visualization_ = 0, header_connection_ = 0,
               header_factsheet_ = 0;
  core::TimeUs next_state_us_ = 0;
  core::TimeUs last_state_us_ = -1'000'000'000;
  core::TimeUs next_visualization_us_ = 0;
  std::string last_state_key_;  // what "on change" compares
  mutable std::mutex mu_;
  FleetCounters counters_;
};

}  // namespace autopilot::fleet
