#include "autopilot/fleet/order_executor.hpp"

#include <cmath>

namespace autopilot::fleet {
namespace {

Error MakeError(const char* type, std::string description, const Order& order) {
  Error e;
  e.type = type;
  e.level = "WARNING";
  e.description = std::move(description);
  e.references.push_back({"orderId", order.order_id});
  e.references.push_back({"orderUpdateId", std::to_string(order.order_update_id)});
  return e;
}

OrderDecision Reject(Error e) {
  OrderDecision d;
  d.kind = OrderDecision::Kind::kRejected;
  d.error = std::move(e);
  return d;
}

}  // namespace

OrderDecision OrderExecutor::Receive(const Order& order, const Where& where,
                                     const Resolver& resolve) {
  const bool same = order.order_id == order_id_;
  if (same && order.order_update_id == order_update_id_) {
    return {OrderDecision::Kind::kRepeated, {}};
  }
  if (same && order.order_update_id < order_update_id_) {
    return Reject(MakeError("orderUpdateError",
                            "orderUpdateId " + std::to_string(order.order_update_id) +
                                " is below the running " + std::to_string(order_update_id_),
                            order));
  }
  // Nothing of the order may be refused later: actions, then every target.
  const auto unsupported = [&order](const char* kind, const std::string& id,
                                    const std::vector<Action>& actions) {
    Error e = MakeError("orderError",
                        std::string(kind) + " " + id + ": action " +
                            actions.front().action_type + " is not supported",
                        order);
    e.references.push_back({std::string(kind) + "Id", id});
    return Reject(std::move(e));
  };
  for (const Node& n : order.nodes) {
    if (!n.actions.empty()) return unsupported("node", n.node_id, n.actions);
  }
  for (const Edge& ed : order.edges) {
    if (!ed.actions.empty()) return unsupported("edge", ed.edge_id, ed.actions);
  }
  const Node& first = order.nodes.front();
  if (same) {
    // An update: it continues from the end of the current base, or from the last node reached.
    std::optional<Node> decision_point;
    for (const Node& n : nodes_) {
      if (n.released) decision_point = n;
    }
    const bool continues =
        decision_point ? first.node_id == decision_point->node_id &&
                             first.sequence_id == decision_point->sequence_id
                       : first.node_id == last_node_id_ &&
                             first.sequence_id == last_node_sequence_id_;
    if (!continues) {
      return Reject(MakeError("orderUpdateError",
                              "the update's first node " + first.node_id + " (sequence " +
                                  std::to_string(first.sequence_id) +
                                  ") is not the end of the running base",
                              order));
    }
  } else {
    if (HasOrder()) {
      return Reject(MakeError("orderError",
                              "order " + order_id_ +
                                  " is still running (or waits for its update): cancel it first",
                              order));
    }
    bool here = first.node_id == last_node_id_ && !last_node_id_.empty();
    if (!here && first.position && where.known) {
      const double dev = first.position->allowed_deviation_xy_m > 0.0
                             ? first.position->allowed_deviation_xy_m
                             : kDefaultDeviationM;
      here = std::hypot(first.position->x - where.x_m, first.position->y - where.y_m) <= dev;
    }
    if (!here) {
      Error e = MakeError("noRouteError",
                          "the first node " + first.node_id +
                              " is neither the last node reached (" +
                              (last_node_id_.empty() ? std::string("none") : last_node_id_) +
                              ") nor where the robot is",
                          order);
      e.references.push_back({"nodeId", first.node_id});
      return Reject(std::move(e));
    }
  }
  for (std::size_t i = 1; i < order.nodes.size(); ++i) {
    const std::string why = resolve ? resolve(order.nodes[i]) : std::string();
    if (!why.empty()) {
      Error e = MakeError("orderError", "node " + order.nodes[i].node_id + ": " + why, order);
      e.references.push_back({"nodeId", order.nodes[i].node_id});
      return Reject(std::move(e));
    }
  }

  OrderDecision d;
  if (same) {
    // Keep what is left up to the decision point; the rest comes from the update.
    while (!nodes_.empty() && nodes_.back().sequence_id > first.sequence_id) nodes_.pop_back();
    while (!edges_.empty() && edges_.back().sequence_id > first.sequence_id) edges_.pop_back();
    d.kind = OrderDecision::Kind::kUpdated;
  } else {
    nodes_.clear();
    edges_.clear();
    order_id_ = order.order_id;
    last_node_id_ = first.node_id;  // the robot is there
    last_node_sequence_id_ = first.sequence_id;
    d.kind = OrderDecision::Kind::kAccepted;
  }
  order_update_id_ = order.order_update_id;
  for (std::size_t i = 1; i < order.nodes.size(); ++i) nodes_.push_back(order.nodes[i]);
  for (const Edge& e : order.edges) edges_.push_back(e);
  return d;
}

std::optional<Node> OrderExecutor::NextNode() const {
  if (nodes_.empty() || !nodes_.front().released) return std::nullopt;
  return nodes_.front();
}

void OrderExecutor::Reached(std::int64_t sequence_id) {
  if (nodes_.empty() || nodes_.front().sequence_id != sequence_id) return;
  last_node_id_ = nodes_.front().node_id;
  last_node_sequence_id_ = sequence_id;
  nodes_.pop_front();
  while (!edges_.empty() && edges_.front().sequence_id < sequence_id) edges_.pop_front();
}

bool OrderExecutor::Cancel() {
  if (!HasOrder()) return false;
  nodes_.clear();
  edges_.clear();
  return true;
}

bool OrderExecutor::Active() const { return NextNode().has_value(); }

bool OrderExecutor::HasOrder() const { return !nodes_.empty(); }

void OrderExecutor::Fill(RobotState* s) const {
  s->order_id = order_id_;
  s->order_update_id = order_update_id_;
  s->last_node_id = last_node_id_;
  s->last_node_sequence_id = last_node_sequence_id_;
  s->node_states.clear();
  for (const Node& n : nodes_) {
    s->node_states.push_back({n.node_id, n.sequence_id, n.released, n.description, n.position});
  }
  s->edge_states.clear();
  for (const Edge& e : edges_) s->edge_states.push_back({e.edge_id, e.sequence_id, e.released});
}

}  // namespace autopilot::fleet
