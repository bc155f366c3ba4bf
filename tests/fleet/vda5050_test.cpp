// VDA 5050 2.1 messages: what the robot writes validates against the specification's JSON
// schemas (tests/data/vda5050/2.1.0, checked by tests/fleet/vda5050_validate.py), and what it
// reads is parsed, or refused with the validationError naming the field.
#include "autopilot/fleet/vda5050.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace autopilot::fleet {
namespace {

constexpr std::int64_t kT = 1'766'669'400'123'456;  // 2025-12-25T13:30:00.123Z

Identity Robot() {
  Identity id;
  id.serial_number = "robot-1";
  return id;
}

Order TwoLegs() {
  Order o;
  o.order_id = "o-1";
  o.order_update_id = 0;
  Node a;
  a.node_id = "here";
  a.sequence_id = 0;
  a.position = NodePosition{1.0, 2.0, 0.5, "campus", 2.0};
  Node b;
  b.node_id = "Hale Library";
  b.sequence_id = 2;
  Node c;
  c.node_id = "Main Building";
  c.sequence_id = 4;
  c.released = false;
  o.nodes = {a, b, c};
  Edge e1;
  e1.edge_id = "e1";
  e1.sequence_id = 1;
  e1.start_node_id = "here";
  e1.end_node_id = "Hale Library";
  Edge e2;
  e2.edge_id = "e2";
  e2.sequence_id = 3;
  e2.released = false;
  e2.start_node_id = "Hale Library";
  e2.end_node_id = "Main Building";
  o.edges = {e1, e2};
  return o;
}

TEST(Vda5050Test, TopicsFollowTheInterfaceVersionManufacturerSerialPattern) {
  EXPECT_EQ(Robot().Topic("state"), "uagv/v2/Autopilot/robot-1/state");
}

TEST(Vda5050Test, TimestampsAreIso8601UtcWithMilliseconds) {
  EXPECT_EQ(IsoTimestamp(kT), "2025-12-25T13:30:00.123Z");
  EXPECT_EQ(IsoTimestamp(0), "1970-01-01T00:00:00.000Z");
}

TEST(Vda5050Test, AnOrderSurvivesItsOwnJson) {
  const Parsed<Order> p = ParseOrder(OrderJson(Robot(), 7, kT, TwoLegs()));
  ASSERT_TRUE(p.message) << p.error.description;
  const Order& o = *p.message;
  EXPECT_EQ(o.header.header_id, 7);
  EXPECT_EQ(o.header.version, "2.1.0");
  EXPECT_EQ(o.order_id, "o-1");
  ASSERT_EQ(o.nodes.size(), 3u);
  ASSERT_TRUE(o.nodes[0].position);
  EXPECT_DOUBLE_EQ(o.nodes[0].position->x, 1.0);
  EXPECT_EQ(o.nodes[0].position->map_id, "campus");
  EXPECT_DOUBLE_EQ(o.nodes[0].position->allowed_deviation_xy_m, 2.0);
  EXPECT_FALSE(o.nodes[2].released);
  EXPECT_EQ(o.edges[1].end_node_id, "Main Building");
  EXPECT_EQ(CheckHeader(o.header, Robot()), "");
}

TEST(Vda5050Test, BrokenOrdersAreValidationErrorsNamingTheField) {
  const std::string good = OrderJson(Robot(), 1, kT, TwoLegs());
  struct Case {
    std::string json;
    std::string field;
  };
  Order bad_seq = TwoLegs();
  bad_seq.nodes[1].sequence_id = 3;
  Order bad_edge = TwoLegs();
  bad_edge.edges[0].end_node_id = "elsewhere";
  Order released_after_horizon = TwoLegs();
  released_after_horizon.nodes[1].released = false;
  Order no_edges = TwoLegs();
  no_edges.edges.clear();
  const Case cases[] = {
      {"{not json", ""},
      {"[1, 2]", ""},
      {R"({"headerId": 1})", "timestamp"},
      {OrderJson(Robot(), 1, kT, bad_seq), "nodes[1].sequenceId"},
      {OrderJson(Robot(), 1, kT, bad_edge), "edges[0].endNodeId"},
      {OrderJson(Robot(), 1, kT, released_after_horizon), "edges[0].released"},
      {OrderJson(Robot(), 1, kT, no_edges), "edges"},
      {std::string(good).replace(good.find("\"orderUpdateId\":0"), 17, "\"orderUpdateId\":-1"),
       "orderUpdateId"},
  };
  for (const Case& c : cases) {
    const Parsed<Order> p = ParseOrder(c.json);
    EXPECT_FALSE(p.message) << c.json;
    EXPECT_EQ(p.error.type, "validationError") << c.json;
    if (!c.field.empty()) {
      bool named = false;
      for (const auto& [k, v] : p.error.references) named |= k == "field" && v == c.field;
      EXPECT_TRUE(named) << c.json << " -> " << p.error.description;
    }
  }
}

TEST(Vda5050Test, AHeaderForAnotherVehicleOrMajorVersionIsRefused) {
  Header h{1, IsoTimestamp(kT), "2.0.0", "Autopilot", "robot-1"};
  EXPECT_EQ(CheckHeader(h, Robot()), "");
  h.version = "3.0.0";
  EXPECT_NE(CheckHeader(h, Robot()), "");
  h.version = "2.1.0";
  h.serial_number = "robot-2";
  EXPECT_NE(CheckHeader(h, Robot()), "");
}

TEST(Vda5050Test, InstantActionsParseWithTheirParameters) {
  Action a{"eStop", "a-1", "HARD", {{"engage", "false"}}};
  const Parsed<InstantActions> p = ParseInstantActions(InstantActionsJson(Robot(), 3, kT, {a}));
  ASSERT_TRUE(p.message) << p.error.description;
  ASSERT_EQ(p.message->actions.size(), 1u);
  EXPECT_EQ(p.message->actions[0].action_type, "eStop");
  ASSERT_EQ(p.message->actions[0].parameters.size(), 1u);
  EXPECT_EQ(p.message->actions[0].parameters[0].value, "false");
  const Parsed<InstantActions> bad =
      ParseInstantActions(R"({"headerId":1,"timestamp":"t","version":"2.1.0",)"
                          R"("manufacturer":"Autopilot","serialNumber":"robot-1",)"
                          R"("actions":[{"actionType":"cancelOrder","actionId":"x",)"
                          R"("blockingType":"SOMETIMES"}]})");
  EXPECT_FALSE(bad.message);
  EXPECT_NE(bad.error.description.find("blockingType"), std::string::npos);
}

// Every kind of message the robot writes, with every optional part it fills, through the
// specification's schemas.
TEST(Vda5050Test, EveryMessageTheRobotWritesValidatesAgainstTheSchemas) {
  RobotState s;
  s.order_id = "o-1";
  s.order_update_id = 2;
  s.last_node_id = "here";
  s.node_states = {{"Hale Library", 2, true, "", std::nullopt},
                   {"p", 4, false, "", NodePosition{3.0, 4.0, std::nullopt, "campus", 0.0}}};
  s.edge_states = {{"e1", 1, true}, {"e2", 3, false}};
  s.driving = true;
  s.distance_since_last_node_m = 12.5;
  s.position_initialized = true;
  s.x_m = 12.25;
  s.y_m = -3.5;
  s.theta_rad = 1.2;
  s.map_id = "campus";
  s.localization_score = 0.9;
  s.battery_charge_percent = 81.0;
  s.battery_voltage_v = 24.4;
  s.action_states = {{"a-1", "cancelOrder", "FINISHED", ""}, {"a-2", "dance", "FAILED", "no"}};
  s.errors = {{"orderError", "WARNING", "node x: unknown place", {{"orderId", "o-0"}}},
              {"GNSS_LOSS", "WARNING", "no GNSS fix for 3 s", {}}};
  s.information = {{"GEO_POSITION", "INFO", "39.18,-96.58"}};
  s.e_stop = "REMOTE";
  const Identity id = Robot();
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "vda5050_capture";
  std::filesystem::create_directories(dir);
  const std::filesystem::path capture = dir / "capture.jsonl";
  {
    std::ofstream out(capture);
    const auto line = [&](const std::string& topic, const std::string& payload) {
      // {"topic": ..., "payload": "<the message as text>"}: the validator's capture format.
      std::string escaped;
      for (char c : payload) {
        if (c == '"' || c == '\\') escaped += '\\';
        escaped += c;
      }
      out << "{\"topic\":\"" << id.Topic(topic) << "\",\"payload\":\"" << escaped << "\"}\n";
    };
    line("state", StateJson(id, 1, kT, s));
    line("state", StateJson(id, 2, kT, RobotState{}));
    line("visualization", VisualizationJson(id, 1, kT, s));
    line("connection", ConnectionJson(id, 1, kT, "ONLINE"));
    line("connection", ConnectionJson(id, 2, kT, "CONNECTIONBROKEN"));
    line("factsheet", FactsheetJson(id, 1, kT, VehicleDescription{}));
    line("order", OrderJson(id, 1, kT, TwoLegs()));
    line("instantActions",
         InstantActionsJson(id, 1, kT, {{"cancelOrder", "a-1", "HARD", {}},
                                        {"eStop", "a-2", "HARD", {{"engage", "true"}}}}));
  }
  const std::string cmd = std::string("/usr/bin/python3 ") + AUTOPILOT_SOURCE_DIR +
                          "/tests/fleet/vda5050_validate.py " + capture.string() +
                          " --schemas " + AUTOPILOT_SOURCE_DIR + "/tests/data/vda5050/2.1.0";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

}  // namespace
}  // namespace autopilot::fleet
