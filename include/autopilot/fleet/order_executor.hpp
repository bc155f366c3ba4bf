#pragma once
// A VDA 5050 order as the robot executes it: which orders and updates it takes (section 6.6 of
// the specification), which node it drives to next, and the node and edge states it reports.
// The robot drives from node to node over its own map: each released node after the first is
// one goal for the mission, its target the node's nodePosition (site map frame) or, without one,
// the named place its nodeId is. Actions on nodes and edges are not supported (refused).
//
// Rules (6.6.2-6.6.4):
//  - a new orderId is taken when no node is left (base or horizon) and its first node is where
//    the robot is: the last node it reached, or a nodePosition within its allowedDeviationXY
//    (default kDefaultDeviationM) of the robot; else "orderError" (still running) /
//    "noRouteError";
//  - the same orderId with the same orderUpdateId is a repeat: ignored;
//  - a lower orderUpdateId is an "orderUpdateError" and the running order goes on;
//  - a higher one continues the order from its first node, which must be the end of the current
//    base (or, the base done, the last node reached): the horizon is replaced;
//  - any node whose target the resolver refuses (an unknown place, another map) is an
//    "orderError" naming the node; nothing of the order is taken.
// Thread-safety: one owner (the fleet task).

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>
#include <string>

#include "autopilot/fleet/vda5050.hpp"

namespace autopilot::fleet {

inline constexpr double kDefaultDeviationM = 3.0;

struct Where {
  bool known = false;
  double x_m = 0.0, y_m = 0.0;
};

struct OrderDecision {
  enum class Kind { kAccepted, kUpdated, kRepeated, kRejected };
  Kind kind = Kind::kRejected;
  Error error;  // kRejected only
};

class OrderExecutor {
 public:
  // "" when the node's target is usable; else why not ("unknown place 'X'").
  using Resolver = std::function<std::string(const Node&)>;

  OrderDecision Receive(const Order& order, const Where& where, const Resolver& resolve);

  // The node to drive to now: the next released node, nullopt when the base is done.
  std::optional<Node> NextNode() const;
  // The robot reached the node NextNode() gave: it and the edge to it are traversed.
  void Reached(std::int64_t sequence_id);
  // cancelOrder: false when there is nothing to cancel (no order, or already done / cancelled).
  bool Cancel();
  // A base left to drive.
  bool Active() const;
  // Nodes left, the base's or a horizon's: the order runs or waits for its update (a new orderId
  // is refused, cancelOrder cancels it).
  bool HasOrder() const;

  const std::string& order_id() const { return order_id_; }
  std::int64_t order_update_id() const { return order_update_id_; }
  const std::string& last_node_id() const { return last_node_id_; }
  std::int64_t last_node_sequence_id() const { return last_node_sequence_id_; }
  // orderId, orderUpdateId, lastNode*, nodeStates and edgeStates into a state message.
  void Fill(RobotState* state) const;

 private:
  std::string order_id_;
  std::int64_t order_update_id_ = 0;
  std::deque<Node> nodes_;  // not yet reached (base, then horizon)
  std::deque<Edge> edges_;  // not yet traversed
  std::string last_node_id_;
  std::int64_t last_node_sequence_id_ = 0;
};

}  // namespace autopilot::fleet
