#include "autopilot/fleet/fleet_node.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "autopilot/safety/supervisor_node.hpp"

namespace autopilot::fleet {
namespace {

constexpr double kMinStateIntervalS = 0.1;  // the factsheet's minStateInterval

bool Has(const std::vector<std::string>& v, const char* name) {
  return std::find(v.begin(), v.end(), name) != v.end();
}

std::string Topic(const std::string& full) {
  const std::size_t slash = full.rfind('/');
  return slash == std::string::npos ? full : full.substr(slash + 1);
}

bool ParamTrue(const Action& a, const char* key, bool fallback) {
  for (const ActionParameter& p : a.parameters) {
    if (p.key == key) return p.value == "true" || p.value == "1";
  }
  return fallback;
}

}  // namespace

core::StatusOr<std::unique_ptr<FleetNode>> FleetNode::Create(
    const FleetNodeOptions& options, std::optional<safety::HmacKey> key, FleetNodeChannels channels,
    FleetTransport transport, TargetOf target_of, std::function<std::int64_t()> wall_clock_us) {
  if (!channels.estops || !channels.commands)
    return core::InvalidArgumentError("fleet node: the e-stop and command channels");
  if (!transport.publish || !transport.take || !transport.sessions)
    return core::InvalidArgumentError("fleet node: a transport");
  if (options.identity.serial_number.empty())
    return core::InvalidArgumentError("fleet node: fleet.serial (the robot's serial number)");
  if (!(options.state_period_s > 0 && options.state_period_s <= 60))
    return core::InvalidArgumentError("fleet node: state_period_s must be in (0, 60]");
  if (!(options.battery_full_v > options.battery_empty_v))
    return core::InvalidArgumentError("fleet node: battery_full_v must be above battery_empty_v");
  if (!target_of || !wall_clock_us)
    return core::InvalidArgumentError("fleet node: a target resolver and a wall clock");
  std::unique_ptr<FleetNode> n(new FleetNode());
  n->options_ = options;
  n->key_ = std::move(key);
  n->channels_ = channels;
  n->transport_ = std::move(transport);
  n->target_of_ = std::move(target_of);
  n->wall_clock_us_ = std::move(wall_clock_us);
  return n;
}

FleetCounters FleetNode::counters() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counters_;
}

std::string FleetNode::ConnectionMessage(std::string_view state) {
  return ConnectionJson(options_.identity, header_connection_++, wall_clock_us_(), state);
}

void FleetNode::PublishRetained(const std::string& topic, std::string payload) {
  // QoS 1 for connection, 0 for the rest (VDA 5050 6.2).
  const int qos = topic == "connection" ? 1 : 0;
  transport_.publish({options_.identity.Topic(topic), std::move(payload), qos, true});
}

void FleetNode::Refuse(Error e) {
  // One warning per kind and reference: a master that resends a bad order does not grow it.
  errors_.erase(std::remove_if(errors_.begin(), errors_.end(),
                               [&](const Error& x) {
                                 return x.type == e.type && x.references == e.references;
                               }),
                errors_.end());
  errors_.push_back(std::move(e));
  if (errors_.size() > 16) errors_.erase(errors_.begin());
  next_state_us_ = 0;
}

void FleetNode::Sign(const std::string& command, const std::string& argument,
                     core::TimeUs now_us) {
  if (!key_) return;
  const std::int64_t wall = wall_clock_us_();
  counter_ = std::max(counter_ + 1, wall);
  safety::OperatorCommand c;
  c.command = command;
  c.argument = argument;
  c.counter = counter_;
  c.time_us = wall;
  channels_.commands->Publish(now_us, safety::SignedCommandMessage(*key_, c));
}

void FleetNode::Step(core::TaskContext& ctx) {
  const core::TimeUs now = ctx.now_us;
  const std::int64_t sessions = transport_.sessions();
  if (sessions != sessions_seen_) {
    // A new session (the first, or after an outage): who we are, retained, and the state now.
    sessions_seen_ = sessions;
    PublishRetained("connection", ConnectionMessage("ONLINE"));
    PublishRetained("factsheet", FactsheetJson(options_.identity, header_factsheet_++,
                                               wall_clock_us_(), options_.vehicle));
    next_state_us_ = 0;
  }
  for (const MqttMessage& m : transport_.take()) Handle(m, now);
  Drive(now);
  const RobotState s = Snapshot();
  // What a change is (VDA 5050 6.10.1): the order and its progress, driving, paused, errors,
  // actions, the e-stop, the operating mode.
  const std::string key = s.order_id + '|' + std::to_string(s.order_update_id) + '|' +
                          s.last_node_id + '|' + std::to_string(s.node_states.size()) + '|' +
                          std::to_string(s.edge_states.size()) + '|' + (s.driving ? 'd' : '-') +
                          (s.paused ? 'p' : '-') + '|' + std::to_string(s.errors.size()) + '|' +
                          std::to_string(s.action_states.size()) + '|' + s.e_stop + '|' +
                          s.operating_mode;
  const bool changed = key != last_state_key_;
  if (now >= next_state_us_ ||
      (changed && now - last_state_us_ >= core::FromSeconds(kMinStateIntervalS))) {
    last_state_key_ = key;
    last_state_us_ = now;
    transport_.publish({options_.identity.Topic("state"),
                        StateJson(options_.identity, header_state_++, wall_clock_us_(), s), 0,
                        false});
    next_state_us_ = now + core::FromSeconds(options_.state_period_s);
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_.states_published;
  }
  if (options_.visualization_period_s > 0 && now >= next_visualization_us_) {
    transport_.publish({options_.identity.Topic("visualization"),
                        VisualizationJson(options_.identity, header_visualization_++,
                                          wall_clock_us_(), s),
                        0, false});
    next_visualization_us_ = now + core::FromSeconds(options_.visualization_period_s);
  }
}

void FleetNode::Handle(const MqttMessage& m, core::TimeUs now_us) {
  const std::string topic = Topic(m.topic);
  if (topic == "order") {
    HandleOrder(m.payload, now_us);
  } else if (topic == "instantActions") {
    HandleInstantActions(m.payload, now_us);
  } else {
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_.messages_refused;
  }
}

void FleetNode::HandleOrder(const std::string& payload, core::TimeUs now_us) {
  (void)now_us;
  Parsed<Order> parsed = ParseOrder(payload);
  if (parsed.message) {
    const std::string bad = CheckHeader(parsed.message->header, options_.identity);
    if (!bad.empty()) {
      parsed.error.type = "validationError";
      parsed.error.description = "header: " + bad;
      parsed.error.references = {{"orderId", parsed.message->order_id}};
      parsed.message.reset();
    }
  }
  if (!parsed.message) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.messages_refused;
      ++counters_.orders_rejected;
    }
    Refuse(std::move(parsed.error));
    return;
  }
  const Order& order = *parsed.message;
  if (!key_) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.orders_rejected;
    }
    Refuse({"orderError", "WARNING",
            "no operator key (safety.operator_key_file): the robot cannot sign the order's goals",
            {{"orderId", order.order_id}}});
    return;
  }
  Where where;
  if (const auto p = channels_.pose ? channels_.pose->Latest() : nullptr;
      p && p->payload.position_initialised) {
    where = {true, p->payload.x_m, p->payload.y_m};
  }
  const OrderDecision d = executor_.Receive(order, where, [this](const Node& n) -> std::string {
    if (n.position && n.position->map_id != options_.map_id)
      return "map '" + n.position->map_id + "' is not this robot's map '" + options_.map_id + "'";
    return target_of_(n).error;
  });
  std::lock_guard<std::mutex> lock(mu_);
  switch (d.kind) {
    case OrderDecision::Kind::kAccepted:
      ++counters_.orders_accepted;
      errors_.clear();  // warnings stand until an order is taken
      leg_.reset();
      next_state_us_ = 0;
      break;
    case OrderDecision::Kind::kUpdated:
      ++counters_.orders_updated;
      // Refusals of earlier messages go; a leg that failed stays failed, and says so.
      errors_.erase(std::remove_if(errors_.begin(), errors_.end(),
                                   [](const Error& e) { return e.type != "navigationError"; }),
                    errors_.end());
      next_state_us_ = 0;
      break;
    case OrderDecision::Kind::kRepeated:
      ++counters_.orders_repeated;
      break;
    case OrderDecision::Kind::kRejected:
      ++counters_.orders_rejected;
      Refuse(d.error);
      break;
  }
}

void FleetNode::HandleInstantActions(const std::string& payload, core::TimeUs now_us) {
  Parsed<InstantActions> parsed = ParseInstantActions(payload);
  // The e-stop first, whatever the rest says: an engage is never refused.
  if (parsed.message) {
    for (const Action& a : parsed.message->actions) {
      if (a.action_type == "eStop" && ParamTrue(a, "engage", true)) {
        autopilot::estop_t e{};
        e.engage = true;
        e.source = "fleet";
        channels_.estops->Publish(now_us, e);
        fleet_estop_ = true;
      }
    }
    const std::string bad = CheckHeader(parsed.message->header, options_.identity);
    if (!bad.empty()) {
      parsed.error = {"validationError", "WARNING", "header: " + bad, {}};
      parsed.message.reset();
    }
  }
  if (!parsed.message) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.messages_refused;
    }
    Refuse(std::move(parsed.error));
    return;
  }
  for (const Action& a : parsed.message->actions) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++counters_.instant_actions;
    }
    ActionState st{a.action_id, a.action_type, "FINISHED", ""};
    if (a.action_type == "cancelOrder") {
      if (executor_.Cancel()) {
        Sign("cancel", "", now_us);
        leg_.reset();
      } else {
        st.status = "FAILED";
        Refuse({"noOrderToCancel", "WARNING", "no order to cancel", {{"actionId", a.action_id}}});
      }
    } else if (a.action_type == "startPause") {
      Sign("pause", "", now_us);
      paused_ = key_.has_value();
    } else if (a.action_type == "stopPause") {
      Sign("unpause", "", now_us);
      paused_ = false;
    } else if (a.action_type == "eStop") {
      if (!ParamTrue(a, "engage", true)) {
        // The fleet lifts only its own e-stop (the latch's last engager), and never resumes:
        // the STOP it latched waits for an operator's signed resume, as after any e-stop.
        const auto sv = channels_.safety ? channels_.safety->Latest() : nullptr;
        const bool ours =
            fleet_estop_ && sv &&
            std::any_of(sv->payload.failing.begin(), sv->payload.failing.end(),
                        [](const std::string& f) { return f == "e-stop engaged by fleet"; });
        if (ours) {
          autopilot::estop_t e{};
          e.engage = false;
          e.source = "fleet";
          channels_.estops->Publish(now_us, e);
          fleet_estop_ = false;
          st.result_description = "released; a signed resume lifts the stop";
        } else {
          st.status = "FAILED";
          st.result_description = "the e-stop is not the fleet's to release";
        }
      }
    } else if (a.action_type == "stateRequest") {
      next_state_us_ = 0;
    } else if (a.action_type == "factsheetRequest") {
      PublishRetained("factsheet", FactsheetJson(options_.identity, header_factsheet_++,
                                                 wall_clock_us_(), options_.vehicle));
    } else {
      st.status = "FAILED";
      st.result_description = "not supported";
      Refuse({"unsupportedAction", "WARNING", "instant action " + a.action_type + " is not supported",
              {{"actionId", a.action_id}, {"actionType", a.action_type}}});
    }
    if (!key_ && (a.action_type == "cancelOrder" || a.action_type == "startPause" ||
                  a.action_type == "stopPause")) {
      st.status = "FAILED";
      st.result_description = "no operator key (safety.operator_key_file)";
    }
    action_states_.push_back(std::move(st));
    if (action_states_.size() > 16) action_states_.erase(action_states_.begin());
  }
  next_state_us_ = 0;
}

void FleetNode::Drive(core::TimeUs now_us) {
  const std::optional<Node> next = executor_.NextNode();
  if (!next) {
    leg_.reset();
    return;
  }
  const auto mission = channels_.mission ? channels_.mission->Latest() : nullptr;
  const std::int64_t goal_id = mission ? mission->payload.goal_id : 0;
  const auto sv = channels_.safety ? channels_.safety->Latest() : nullptr;
  const bool held = paused_ || (sv && !sv->payload.drive_allowed);
  if (!leg_ || leg_->sequence_id != next->sequence_id) {
    if (paused_) return;  // the next leg waits for stopPause
    const GoalTarget t = target_of_(*next);
    leg_ = Leg{next->sequence_id, next->node_id, t.argument, now_us, false, false, goal_id};
    if (!t.error.empty()) {
      leg_->failed = true;
      Refuse({"orderError", "WARNING", "node " + next->node_id + ": " + t.error,
              {{"orderId", executor_.order_id()}, {"nodeId", next->node_id}}});
      return;
    }
    Sign("goal", t.argument, now_us);
    std::lock_guard<std::mutex> lock(mu_);
    ++counters_.goals_sent;
    return;
  }
  if (leg_->failed) return;
  // A goal the mission has not taken yet waits while the robot may not drive (paused, a WAIT):
  // the mission takes it once driving is allowed.
  if (!leg_->taken && held) leg_->sent_us = now_us;
  if (mission && leg_->taken && goal_id > leg_->goal_id_at_send &&
      mission->payload.goal != leg_->argument) {
    // Another goal (an operator's, a cancel, the return to the start) replaced this leg's.
    leg_->failed = true;
    const std::string why =
        mission->payload.returning
            ? "returning to the start (" + mission->payload.return_reason + ")"
            : mission->payload.goal.empty() ? std::string("its goal was cancelled")
                                            : "another goal replaced it: " + mission->payload.goal;
    Refuse({"navigationError", "WARNING", "the mission to " + leg_->node_id + " ended: " + why,
            {{"orderId", executor_.order_id()}, {"nodeId", leg_->node_id}}});
    return;
  }
  if (mission && mission->payload.goal == leg_->argument && goal_id > leg_->goal_id_at_send) {
    const std::string& state = mission->payload.state;
    if (state == "routing" || state == "driving" || state == "failsafe") leg_->taken = true;
    if (state == "arrived") {
      executor_.Reached(leg_->sequence_id);
      leg_.reset();
      next_state_us_ = 0;
      if (!executor_.HasOrder()) {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.orders_completed;
      }
      return;
    }
    if (state == "failed" || state == "returned" || state == "idle") {
      leg_->failed = true;
      Refuse({"navigationError", "WARNING",
              "the mission to " + leg_->node_id + " ended " + state +
                  (mission->payload.return_reason.empty() ? std::string()
                                                          : " (" + mission->payload.return_reason + ")"),
              {{"orderId", executor_.order_id()}, {"nodeId", leg_->node_id}}});
      return;
    }
  }
  if (!leg_->taken && now_us - leg_->sent_us > core::FromSeconds(options_.goal_taken_timeout_s)) {
    leg_->failed = true;
    Refuse({"navigationError", "WARNING",
            "the goal " + leg_->argument + " was not taken in " +
                std::to_string(static_cast<int>(options_.goal_taken_timeout_s)) + " s" +
                (sv ? ": " + sv->payload.last_command_result : std::string()),
            {{"orderId", executor_.order_id()}, {"nodeId", leg_->node_id}}});
  }
}

RobotState FleetNode::Snapshot() const {
  RobotState s;
  executor_.Fill(&s);
  s.map_id = options_.map_id;
  if (const auto p = channels_.pose ? channels_.pose->Latest() : nullptr) {
    const auto& e = p->payload;
    s.position_initialized = e.position_initialised;
    s.x_m = e.x_m;
    s.y_m = e.y_m;
    s.theta_rad = e.yaw_rad;
    const double std_m = static_cast<double>(e.position_std_m);
    s.localization_score = e.converged ? std::clamp(1.0 - std_m / 3.0, 0.0, 1.0) : 0.0;
    s.deviation_xy_m = 2.0 * std_m;
    s.vx_mps = e.speed_mps;
    s.omega_radps = e.yaw_rate_radps;
    s.driving = std::abs(e.speed_mps) > 0.05f;
    if (e.position_initialised) {
      char ll[64];
      std::snprintf(ll, sizeof(ll), "%.7f,%.7f", e.lat_deg, e.lon_deg);
      s.information.push_back({"GEO_POSITION", "INFO", ll});
    }
  }
  if (const auto m = channels_.mega ? channels_.mega->Latest() : nullptr) {
    const double v = m->payload.battery_main_v;
    s.battery_voltage_v = v;
    s.battery_charge_percent = std::clamp(
        100.0 * (v - options_.battery_empty_v) / (options_.battery_full_v - options_.battery_empty_v),
        0.0, 100.0);
  }
  s.paused = paused_;
  s.errors = errors_;
  if (const auto sv = channels_.safety ? channels_.safety->Latest() : nullptr) {
    const auto& f = sv->payload.faults;
    s.paused = Has(f, "PAUSED");  // what the supervisor holds, whoever paused it
    if (Has(f, "ESTOP")) s.e_stop = fleet_estop_ ? "REMOTE" : "MANUAL";
    else if (Has(f, "BUMP_IR")) s.e_stop = "AUTOACK";
    s.field_violation = Has(f, "BUMP_IR");
    if (!sv->payload.armed) s.operating_mode = "SEMIAUTOMATIC";
    // The supervisor's reasons, as warnings without an order reference.
    for (std::size_t i = 0; i < sv->payload.failing.size() && i < f.size(); ++i) {
      if (f[i] == "PAUSED") continue;
      s.errors.push_back({f[i], "WARNING", sv->payload.failing[i], {}});
    }
  }
  if (const auto m = channels_.mission ? channels_.mission->Latest() : nullptr) {
    s.information.push_back({"MISSION", "INFO", m->payload.state + (m->payload.goal.empty()
                                                                        ? std::string()
                                                                        : " " + m->payload.goal)});
  }
  s.action_states = action_states_;
  return s;
}

}  // namespace autopilot::fleet
