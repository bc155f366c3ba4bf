#pragma once
// VDA 5050 2.1 messages (MQTT + JSON, the fleet managers' interface): what the robot reads
// (order, instantActions) and what it writes (state, connection, factsheet, visualization), as
// the specification's JSON schemas say (tests validate every message against them).
// Topics: <interface>/<major version>/<manufacturer>/<serialNumber>/<topic>, e.g.
//   uagv/v2/Autopilot/robot-1/order
// Units: metres and radians in the site's ENU map frame (x east, y north; theta from x), m/s,
// rad/s; battery charge in percent. Times in headers: ISO 8601 UTC with milliseconds.
// Parsing never throws: a message that is not JSON, misses a required field or has one of the
// wrong type gives the VDA 5050 error a vehicle reports for it ("validationError", with the
// field as its reference). Thread-safety: plain values and free functions.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::fleet {

inline constexpr const char* kProtocolVersion = "2.1.0";

struct Identity {
  std::string interface_name = "uagv";
  std::string major_version = "v2";
  std::string manufacturer = "Autopilot";
  std::string serial_number;
  // "uagv/v2/Autopilot/robot-1/state"
  std::string Topic(std::string_view topic) const;
};

// A message's header fields as the sender wrote them (the robot's own are made by Header()).
struct Header {
  std::int64_t header_id = 0;
  std::string timestamp;
  std::string version;
  std::string manufacturer;
  std::string serial_number;
};

struct ActionParameter {
  std::string key;
  std::string value;  // the JSON value as text (a string's value without quotes)
};

struct Action {
  std::string action_type;  // "cancelOrder", "startPause", ...
  std::string action_id;
  std::string blocking_type = "HARD";  // NONE, SOFT, HARD
  std::vector<ActionParameter> parameters;
};

struct NodePosition {
  double x = 0.0;
  double y = 0.0;
  std::optional<double> theta;
  std::string map_id;
  double allowed_deviation_xy_m = 0.0;  // 0: not given
};

struct Node {
  std::string node_id;
  std::int64_t sequence_id = 0;
  bool released = true;
  std::string description;
  std::optional<NodePosition> position;
  std::vector<Action> actions;
};

struct Edge {
  std::string edge_id;
  std::int64_t sequence_id = 0;
  bool released = true;
  std::string start_node_id;
  std::string end_node_id;
  std::optional<double> max_speed_mps;
  std::vector<Action> actions;
};

struct Order {
  Header header;
  std::string order_id;
  std::int64_t order_update_id = 0;
  std::vector<Node> nodes;
  std::vector<Edge> edges;
};

struct InstantActions {
  Header header;
  std::vector<Action> actions;
};

// An error as state.errors carries it.
struct Error {
  std::string type;           // "validationError", "orderError", "orderUpdateError", ...
  std::string level = "WARNING";  // WARNING or FATAL
  std::string description;
  std::vector<std::pair<std::string, std::string>> references;  // referenceKey, referenceValue
};

// A parse result: the message, or the error the vehicle reports for it.
template <typename T>
struct Parsed {
  std::optional<T> message;
  Error error;  // meaningful when !message
};

// The order as received; node and edge sequence ids must run 0, 1, 2, ... alternating node,
// edge (even for nodes, odd for edges), each edge between the nodes beside it, the base (released
// elements) a prefix. A broken rule is a "validationError" naming the field.
Parsed<Order> ParseOrder(std::string_view json);
Parsed<InstantActions> ParseInstantActions(std::string_view json);
// The sender and version fields, for every inbound topic; "" when the header is acceptable.
std::string CheckHeader(const Header& header, const Identity& identity);

// --- What the robot writes ------------------------------------------------------------------

struct NodeState {
  std::string node_id;
  std::int64_t sequence_id = 0;
  bool released = true;
  std::string description;
  std::optional<NodePosition> position;
};

struct EdgeState {
  std::string edge_id;
  std::int64_t sequence_id = 0;
  bool released = true;
};

struct ActionState {
  std::string action_id;
  std::string action_type;
  std::string status;  // WAITING, INITIALIZING, RUNNING, PAUSED, FINISHED, FAILED
  std::string result_description;
};

struct Information {
  std::string type;
  std::string level = "INFO";  // INFO or DEBUG
  std::string description;
};

// The robot as the fleet sees it.
struct RobotState {
  std::string order_id;  // "" = none yet
  std::int64_t order_update_id = 0;
  std::string last_node_id;
  std::int64_t last_node_sequence_id = 0;
  std::vector<NodeState> node_states;
  std::vector<EdgeState> edge_states;
  bool driving = false;
  bool paused = false;
  bool new_base_request = false;
  double distance_since_last_node_m = -1.0;  // < 0: not reported
  // agvPosition
  bool position_initialized = false;
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;
  std::string map_id;
  double localization_score = 0.0;  // 0..1
  double deviation_xy_m = 0.0;
  // velocity (vehicle frame)
  double vx_mps = 0.0, vy_mps = 0.0, omega_radps = 0.0;
  // batteryState
  double battery_charge_percent = 0.0;
  double battery_voltage_v = 0.0;
  bool charging = false;
  double reach_m = -1.0;  // < 0: not reported
  std::string operating_mode = "AUTOMATIC";  // AUTOMATIC, SEMIAUTOMATIC, MANUAL, SERVICE, TEACHIN
  std::vector<ActionState> action_states;
  std::vector<Error> errors;
  std::vector<Information> information;
  // safetyState
  std::string e_stop = "NONE";  // AUTOACK, MANUAL, REMOTE, NONE
  bool field_violation = false;
};

struct VehicleDescription {
  std::string series_name = "autopilot";
  std::string series_description;
  std::string agv_kinematic = "THREEWHEEL";  // DIFF, OMNI, THREEWHEEL (the bicycle model: a car)
  std::string agv_class = "CARRIER";
  double max_load_kg = 5.0;
  double speed_max_mps = 1.5;
  double speed_min_mps = 0.0;
  double acceleration_max_mps2 = 1.5;
  double deceleration_max_mps2 = 2.0;
  double length_m = 0.5;
  double width_m = 0.3;
  double height_m = 0.3;
  std::vector<std::string> localization_types = {"NATURAL"};
  std::vector<std::string> navigation_types = {"AUTONOMOUS"};
};

// ISO 8601 UTC with milliseconds: "2026-12-25T13:40:03.120Z".
std::string IsoTimestamp(std::int64_t unix_us);

// Each takes the header id the topic is at (incremented by the caller per topic) and the wall
// clock in unix microseconds.
std::string StateJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                      const RobotState& state);
// connectionState: ONLINE, OFFLINE, CONNECTIONBROKEN.
std::string ConnectionJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                           std::string_view connection_state);
std::string FactsheetJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                          const VehicleDescription& vehicle);
std::string VisualizationJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                              const RobotState& state);

// Serialises an order back (the dispatcher's side, and tests).
std::string OrderJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                      const Order& order);
std::string InstantActionsJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                               const std::vector<Action>& actions);

}  // namespace autopilot::fleet
