// The order rules of VDA 5050 2.1 (section 6.6) as the robot applies them: new orders, repeats,
// updates that continue the base, out-of-sequence updates, unknown places, cancellation.
#include "autopilot/fleet/order_executor.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace autopilot::fleet {
namespace {

using Kind = OrderDecision::Kind;

// Nodes named by their ids (places), sequence ids 0, 2, 4, ...; the first `released` are base.
Order Make(const std::string& id, std::int64_t update, const std::vector<std::string>& nodes,
           std::size_t released, std::int64_t first_sequence = 0) {
  Order o;
  o.order_id = id;
  o.order_update_id = update;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    Node n;
    n.node_id = nodes[i];
    n.sequence_id = first_sequence + 2 * static_cast<std::int64_t>(i);
    n.released = i < released;
    o.nodes.push_back(n);
    if (i > 0) {
      Edge e;
      e.edge_id = nodes[i - 1] + "->" + nodes[i];
      e.sequence_id = n.sequence_id - 1;
      e.released = i < released;
      e.start_node_id = nodes[i - 1];
      e.end_node_id = nodes[i];
      o.edges.push_back(e);
    }
  }
  return o;
}

const OrderExecutor::Resolver kKnown = [](const Node& n) -> std::string {
  return n.node_id == "Atlantis" ? "unknown place 'Atlantis'" : "";
};

Where At(double x, double y) { return {true, x, y}; }

TEST(OrderExecutorTest, AFirstOrderStartsWhereTheRobotIs) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A", "B"}, 3);
  o.nodes[0].position = NodePosition{10.0, 5.0, std::nullopt, "campus", 0.0};
  EXPECT_EQ(ex.Receive(o, At(11.0, 6.0), kKnown).kind, Kind::kAccepted);
  EXPECT_EQ(ex.last_node_id(), "here");
  ASSERT_TRUE(ex.NextNode());
  EXPECT_EQ(ex.NextNode()->node_id, "A");
  RobotState s;
  ex.Fill(&s);
  EXPECT_EQ(s.node_states.size(), 2u);
  EXPECT_EQ(s.edge_states.size(), 2u);
  ex.Reached(2);
  ex.Fill(&s);
  EXPECT_EQ(s.last_node_id, "A");
  EXPECT_EQ(s.last_node_sequence_id, 2);
  EXPECT_EQ(s.node_states.size(), 1u);
  EXPECT_EQ(s.edge_states.size(), 1u);
  ex.Reached(4);
  EXPECT_FALSE(ex.Active());
  ex.Fill(&s);
  EXPECT_TRUE(s.node_states.empty());
  EXPECT_TRUE(s.edge_states.empty());
  EXPECT_EQ(s.last_node_id, "B");
}

TEST(OrderExecutorTest, AFirstNodeFarFromTheRobotIsNoRoute) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"there", "A"}, 2);
  o.nodes[0].position = NodePosition{100.0, 0.0, std::nullopt, "campus", 0.0};
  const OrderDecision d = ex.Receive(o, At(0.0, 0.0), kKnown);
  EXPECT_EQ(d.kind, Kind::kRejected);
  EXPECT_EQ(d.error.type, "noRouteError");
  // Within its allowedDeviationXY it is where the robot is.
  o.nodes[0].position->allowed_deviation_xy_m = 150.0;
  EXPECT_EQ(ex.Receive(o, At(0.0, 0.0), kKnown).kind, Kind::kAccepted);
}

TEST(OrderExecutorTest, TheSameOrderTwiceIsExecutedOnce) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A"}, 2);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  ex.Reached(2);
  EXPECT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kRepeated);
  EXPECT_FALSE(ex.Active());  // not driven again
}

TEST(OrderExecutorTest, ALowerUpdateIsAnOrderUpdateErrorAndTheOrderGoesOn) {
  OrderExecutor ex;
  Order o = Make("o1", 3, {"here", "A", "B"}, 3);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  const OrderDecision d = ex.Receive(Make("o1", 2, {"A", "C"}, 2, 2), At(0, 0), kKnown);
  EXPECT_EQ(d.kind, Kind::kRejected);
  EXPECT_EQ(d.error.type, "orderUpdateError");
  EXPECT_EQ(ex.order_update_id(), 3);
  EXPECT_EQ(ex.NextNode()->node_id, "A");
}

TEST(OrderExecutorTest, AnUpdateContinuesFromTheEndOfTheBase) {
  OrderExecutor ex;
  // Base here -> A, horizon B.
  Order o = Make("o1", 0, {"here", "A", "B"}, 2);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  // An update that does not start at the decision point (A, sequence 2) is refused.
  EXPECT_EQ(ex.Receive(Make("o1", 1, {"B", "C"}, 2, 4), At(0, 0), kKnown).error.type,
            "orderUpdateError");
  // From A: the horizon is replaced by C, released.
  EXPECT_EQ(ex.Receive(Make("o1", 1, {"A", "C"}, 2, 2), At(0, 0), kKnown).kind, Kind::kUpdated);
  RobotState s;
  ex.Fill(&s);
  ASSERT_EQ(s.node_states.size(), 2u);
  EXPECT_EQ(s.node_states[0].node_id, "A");
  EXPECT_EQ(s.node_states[1].node_id, "C");
  EXPECT_TRUE(s.node_states[1].released);
  ex.Reached(2);
  ex.Reached(4);
  EXPECT_FALSE(ex.Active());
  // After the base is done, an update continues from the last node reached.
  EXPECT_EQ(ex.Receive(Make("o1", 2, {"C", "D"}, 2, 4), At(0, 0), kKnown).kind, Kind::kUpdated);
  EXPECT_EQ(ex.NextNode()->node_id, "D");
}

TEST(OrderExecutorTest, ANewOrderWhileDrivingIsRefusedUntilCancelled) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A"}, 2);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  Order other = Make("o2", 0, {"here", "B"}, 2);
  other.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  EXPECT_EQ(ex.Receive(other, At(0, 0), kKnown).error.type, "orderError");
  EXPECT_TRUE(ex.Cancel());
  EXPECT_FALSE(ex.Cancel());  // nothing left to cancel
  EXPECT_EQ(ex.Receive(other, At(0, 0), kKnown).kind, Kind::kAccepted);
}

TEST(OrderExecutorTest, AnOrderWaitingForItsUpdateIsStillAnOrder) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A", "B"}, 2);  // base here -> A, horizon B
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  ex.Reached(2);
  EXPECT_FALSE(ex.Active());   // nothing released left to drive
  EXPECT_TRUE(ex.HasOrder());  // but the horizon waits for its update
  Order other = Make("o2", 0, {"A", "C"}, 2);
  EXPECT_EQ(ex.Receive(other, Where{}, kKnown).error.type, "orderError");
  EXPECT_TRUE(ex.Cancel());
  EXPECT_FALSE(ex.HasOrder());
  EXPECT_EQ(ex.Receive(other, Where{}, kKnown).kind, Kind::kAccepted);
}

TEST(OrderExecutorTest, AnUnknownPlaceRefusesTheWholeOrder) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A", "Atlantis"}, 3);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  const OrderDecision d = ex.Receive(o, At(0, 0), kKnown);
  EXPECT_EQ(d.kind, Kind::kRejected);
  EXPECT_EQ(d.error.type, "orderError");
  EXPECT_NE(d.error.description.find("Atlantis"), std::string::npos);
  EXPECT_EQ(ex.order_id(), "");
  EXPECT_FALSE(ex.Active());
}

TEST(OrderExecutorTest, NodeActionsAreNotSupported) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A"}, 2);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  o.nodes[1].actions.push_back({"pick", "a1", "HARD", {}});
  const OrderDecision d = ex.Receive(o, At(0, 0), kKnown);
  EXPECT_EQ(d.kind, Kind::kRejected);
  EXPECT_EQ(d.error.type, "orderError");
}

TEST(OrderExecutorTest, AFollowingOrderStartsAtTheLastNodeReached) {
  OrderExecutor ex;
  Order o = Make("o1", 0, {"here", "A"}, 2);
  o.nodes[0].position = NodePosition{0, 0, std::nullopt, "campus", 0.0};
  ASSERT_EQ(ex.Receive(o, At(0, 0), kKnown).kind, Kind::kAccepted);
  ex.Reached(2);
  // Where the robot is now is node A, whatever its coordinates.
  EXPECT_EQ(ex.Receive(Make("o2", 0, {"A", "B"}, 2), Where{}, kKnown).kind, Kind::kAccepted);
  EXPECT_EQ(ex.Receive(Make("o3", 0, {"B", "C"}, 2), Where{}, kKnown).error.type, "orderError");
}

}  // namespace
}  // namespace autopilot::fleet
