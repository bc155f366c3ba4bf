#include "autopilot/fleet/vda5050.hpp"

#include <json/json.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <set>

namespace autopilot::fleet {
namespace {

// A field check that remembers the first failure as the VDA 5050 validationError.
class Reader {
 public:
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& field() const { return field_; }

  void Fail(const std::string& field, const std::string& what) {
    if (!ok()) return;
    field_ = field;
    error_ = field + ": " + what;
  }
  std::string String(const Json::Value& o, const char* key, const std::string& path,
                     bool required = true) {
    const Json::Value& v = o[key];
    if (v.isNull()) {
      if (required) Fail(path + key, "missing");
      return "";
    }
    if (!v.isString()) {
      Fail(path + key, "not a string");
      return "";
    }
    return v.asString();
  }
  std::int64_t Uint32(const Json::Value& o, const char* key, const std::string& path,
                      bool required = true) {
    const Json::Value& v = o[key];
    if (v.isNull()) {
      if (required) Fail(path + key, "missing");
      return 0;
    }
    if (!v.isIntegral() || v.asInt64() < 0 || v.asInt64() > 4294967295LL) {
      Fail(path + key, "not an integer in [0, 2^32)");
      return 0;
    }
    return v.asInt64();
  }
  bool Bool(const Json::Value& o, const char* key, const std::string& path, bool fallback,
            bool required = true) {
    const Json::Value& v = o[key];
    if (v.isNull()) {
      if (required) Fail(path + key, "missing");
      return fallback;
    }
    if (!v.isBool()) {
      Fail(path + key, "not a boolean");
      return fallback;
    }
    return v.asBool();
  }
  std::optional<double> Number(const Json::Value& o, const char* key, const std::string& path,
                               bool required = false) {
    const Json::Value& v = o[key];
    if (v.isNull()) {
      if (required) Fail(path + key, "missing");
      return std::nullopt;
    }
    if (!v.isNumeric() || !std::isfinite(v.asDouble())) {
      Fail(path + key, "not a finite number");
      return std::nullopt;
    }
    return v.asDouble();
  }
  const Json::Value& Array(const Json::Value& o, const char* key, const std::string& path,
                           bool required = true) {
    static const Json::Value empty(Json::arrayValue);
    const Json::Value& v = o[key];
    if (v.isNull()) {
      if (required) Fail(path + key, "missing");
      return empty;
    }
    if (!v.isArray()) {
      Fail(path + key, "not an array");
      return empty;
    }
    return v;
  }

 private:
  std::string error_;
  std::string field_;
};

bool ParseJson(std::string_view text, Json::Value* out, std::string* error) {
  Json::CharReaderBuilder b;
  Json::CharReaderBuilder::strictMode(&b.settings_);
  b.settings_["stackLimit"] = 64;
  const std::unique_ptr<Json::CharReader> reader(b.newCharReader());
  if (!reader->parse(text.data(), text.data() + text.size(), out, error)) return false;
  if (!out->isObject()) {
    *error = "not a JSON object";
    return false;
  }
  return true;
}

Header ReadHeader(Reader& r, const Json::Value& o) {
  Header h;
  h.header_id = r.Uint32(o, "headerId", "");
  h.timestamp = r.String(o, "timestamp", "");
  h.version = r.String(o, "version", "");
  h.manufacturer = r.String(o, "manufacturer", "");
  h.serial_number = r.String(o, "serialNumber", "");
  return h;
}

std::vector<Action> ReadActions(Reader& r, const Json::Value& array, const std::string& path) {
  static const std::set<std::string> kBlocking = {"NONE", "SOFT", "HARD"};
  std::vector<Action> out;
  for (Json::ArrayIndex i = 0; i < array.size() && r.ok(); ++i) {
    const std::string p = path + "[" + std::to_string(i) + "].";
    const Json::Value& a = array[i];
    if (!a.isObject()) {
      r.Fail(p, "not an object");
      break;
    }
    Action act;
    act.action_type = r.String(a, "actionType", p);
    act.action_id = r.String(a, "actionId", p);
    act.blocking_type = r.String(a, "blockingType", p);
    if (r.ok() && kBlocking.count(act.blocking_type) == 0)
      r.Fail(p + "blockingType", "not NONE, SOFT or HARD");
    const Json::Value& params = r.Array(a, "actionParameters", p, false);
    for (Json::ArrayIndex k = 0; k < params.size() && r.ok(); ++k) {
      const std::string pp = p + "actionParameters[" + std::to_string(k) + "].";
      const Json::Value& kv = params[k];
      if (!kv.isObject()) {
        r.Fail(pp, "not an object");
        break;
      }
      ActionParameter param;
      param.key = r.String(kv, "key", pp);
      if (kv["value"].isNull()) {
        r.Fail(pp + "value", "missing");
      } else if (kv["value"].isString()) {
        param.value = kv["value"].asString();
      } else {
        Json::StreamWriterBuilder w;
        w["indentation"] = "";
        param.value = Json::writeString(w, kv["value"]);
      }
      act.parameters.push_back(std::move(param));
    }
    out.push_back(std::move(act));
  }
  return out;
}

Error ValidationError(const Reader& r, const std::string& reference_key,
                      const std::string& reference_value) {
  Error e;
  e.type = "validationError";
  e.level = "WARNING";
  e.description = r.error();
  if (!r.field().empty()) e.references.push_back({"field", r.field()});
  if (!reference_value.empty()) e.references.push_back({reference_key, reference_value});
  return e;
}

// The message as a JSON object, or the validationError a vehicle reports for text that is not.
bool OpenMessage(std::string_view json, Json::Value* o, Reader* r, Error* error) {
  std::string perr;
  if (ParseJson(json, o, &perr)) return true;
  r->Fail("", "not JSON: " + perr.substr(0, perr.find('\n')));
  *error = ValidationError(*r, "", "");
  return false;
}

Json::Value HeaderJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us) {
  Json::Value o(Json::objectValue);
  o["headerId"] = Json::Int64(header_id);
  o["timestamp"] = IsoTimestamp(unix_us);
  o["version"] = kProtocolVersion;
  o["manufacturer"] = id.manufacturer;
  o["serialNumber"] = id.serial_number;
  return o;
}

std::string Write(const Json::Value& v) {
  Json::StreamWriterBuilder w;
  w["indentation"] = "";
  w["precision"] = 6;
  w["precisionType"] = "decimal";
  return Json::writeString(w, v);
}

// Rounds to 1 mm / 1 mrad: enough for a map, and stable text.
double Milli(double v) { return std::round(v * 1000.0) / 1000.0; }

Json::Value PositionJson(const NodePosition& p) {
  Json::Value o(Json::objectValue);
  o["x"] = Milli(p.x);
  o["y"] = Milli(p.y);
  if (p.theta) o["theta"] = Milli(*p.theta);
  o["mapId"] = p.map_id;
  if (p.allowed_deviation_xy_m > 0.0) o["allowedDeviationXY"] = p.allowed_deviation_xy_m;
  return o;
}

Json::Value ActionsJson(const std::vector<Action>& actions) {
  Json::Value a(Json::arrayValue);
  for (const Action& act : actions) {
    Json::Value o(Json::objectValue);
    o["actionType"] = act.action_type;
    o["actionId"] = act.action_id;
    o["blockingType"] = act.blocking_type;
    if (!act.parameters.empty()) {
      Json::Value ps(Json::arrayValue);
      for (const ActionParameter& p : act.parameters) {
        Json::Value kv(Json::objectValue);
        kv["key"] = p.key;
        kv["value"] = p.value;
        ps.append(kv);
      }
      o["actionParameters"] = ps;
    }
    a.append(o);
  }
  return a;
}

Json::Value ErrorJson(const Error& e) {
  Json::Value o(Json::objectValue);
  o["errorType"] = e.type;
  o["errorLevel"] = e.level;
  if (!e.description.empty()) o["errorDescription"] = e.description;
  if (!e.references.empty()) {
    Json::Value refs(Json::arrayValue);
    for (const auto& [k, v] : e.references) {
      Json::Value r(Json::objectValue);
      r["referenceKey"] = k;
      r["referenceValue"] = v;
      refs.append(r);
    }
    o["errorReferences"] = refs;
  }
  return o;
}

Json::Value AgvPositionJson(const RobotState& s) {
  Json::Value p(Json::objectValue);
  p["x"] = Milli(s.x_m);
  p["y"] = Milli(s.y_m);
  p["theta"] = Milli(s.theta_rad);
  p["mapId"] = s.map_id;
  p["positionInitialized"] = s.position_initialized;
  p["localizationScore"] = Milli(s.localization_score);
  p["deviationRange"] = Milli(s.deviation_xy_m);
  return p;
}

Json::Value VelocityJson(const RobotState& s) {
  Json::Value v(Json::objectValue);
  v["vx"] = Milli(s.vx_mps);
  v["vy"] = Milli(s.vy_mps);
  v["omega"] = Milli(s.omega_radps);
  return v;
}

}  // namespace

std::string Identity::Topic(std::string_view topic) const {
  return interface_name + "/" + major_version + "/" + manufacturer + "/" + serial_number + "/" +
         std::string(topic);
}

std::string IsoTimestamp(std::int64_t unix_us) {
  const std::time_t secs = static_cast<std::time_t>(unix_us / 1'000'000);
  const int ms = static_cast<int>((unix_us % 1'000'000) / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

std::string CheckHeader(const Header& header, const Identity& identity) {
  // Major version must match; the minor may differ (2.0 masters talk to 2.1 vehicles).
  if (header.version.empty() || header.version[0] != kProtocolVersion[0] ||
      (header.version.size() > 1 && header.version[1] != '.')) {
    return "version " + header.version + " is not " + std::string(1, kProtocolVersion[0]) + ".x";
  }
  if (header.manufacturer != identity.manufacturer)
    return "manufacturer " + header.manufacturer + " is not " + identity.manufacturer;
  if (header.serial_number != identity.serial_number)
    return "serialNumber " + header.serial_number + " is not " + identity.serial_number;
  return "";
}

Parsed<Order> ParseOrder(std::string_view json) {
  Parsed<Order> out;
  Json::Value o;
  Reader r;
  if (!OpenMessage(json, &o, &r, &out.error)) return out;
  Order order;
  order.header = ReadHeader(r, o);
  order.order_id = r.String(o, "orderId", "");
  order.order_update_id = r.Uint32(o, "orderUpdateId", "");
  if (r.ok() && order.order_id.empty()) r.Fail("orderId", "empty");
  const Json::Value& nodes = r.Array(o, "nodes", "");
  const Json::Value& edges = r.Array(o, "edges", "");
  for (Json::ArrayIndex i = 0; i < nodes.size() && r.ok(); ++i) {
    const std::string p = "nodes[" + std::to_string(i) + "].";
    const Json::Value& n = nodes[i];
    if (!n.isObject()) {
      r.Fail(p, "not an object");
      break;
    }
    Node node;
    node.node_id = r.String(n, "nodeId", p);
    node.sequence_id = r.Uint32(n, "sequenceId", p);
    node.released = r.Bool(n, "released", p, true);
    node.description = r.String(n, "nodeDescription", p, false);
    if (!n["nodePosition"].isNull()) {
      const Json::Value& np = n["nodePosition"];
      const std::string pp = p + "nodePosition.";
      if (!np.isObject()) {
        r.Fail(p + "nodePosition", "not an object");
        break;
      }
      NodePosition pos;
      pos.x = r.Number(np, "x", pp, true).value_or(0.0);
      pos.y = r.Number(np, "y", pp, true).value_or(0.0);
      pos.theta = r.Number(np, "theta", pp);
      pos.map_id = r.String(np, "mapId", pp);
      const auto dev = r.Number(np, "allowedDeviationXY", pp);
      if (dev && *dev < 0.0) r.Fail(pp + "allowedDeviationXY", "negative");
      pos.allowed_deviation_xy_m = dev.value_or(0.0);
      node.position = pos;
    }
    node.actions = ReadActions(r, r.Array(n, "actions", p), p + "actions");
    order.nodes.push_back(std::move(node));
  }
  for (Json::ArrayIndex i = 0; i < edges.size() && r.ok(); ++i) {
    const std::string p = "edges[" + std::to_string(i) + "].";
    const Json::Value& e = edges[i];
    if (!e.isObject()) {
      r.Fail(p, "not an object");
      break;
    }
    Edge edge;
    edge.edge_id = r.String(e, "edgeId", p);
    edge.sequence_id = r.Uint32(e, "sequenceId", p);
    edge.released = r.Bool(e, "released", p, true);
    edge.start_node_id = r.String(e, "startNodeId", p);
    edge.end_node_id = r.String(e, "endNodeId", p);
    edge.max_speed_mps = r.Number(e, "maxSpeed", p);
    edge.actions = ReadActions(r, r.Array(e, "actions", p), p + "actions");
    order.edges.push_back(std::move(edge));
  }
  // The graph: nodes and edges alternate along the sequence ids, each edge joins its
  // neighbours, and the base (released) comes before the horizon.
  if (r.ok() && order.nodes.empty()) r.Fail("nodes", "an order needs at least one node");
  if (r.ok() && order.edges.size() + 1 != order.nodes.size())
    r.Fail("edges", "an order of n nodes has n - 1 edges");
  for (std::size_t i = 0; i < order.nodes.size() && r.ok(); ++i) {
    const std::int64_t want = order.nodes.front().sequence_id + 2 * static_cast<std::int64_t>(i);
    if (order.nodes[i].sequence_id != want)
      r.Fail("nodes[" + std::to_string(i) + "].sequenceId",
             "expected " + std::to_string(want) + " (nodes and edges alternate)");
    if (order.nodes[i].node_id.empty())
      r.Fail("nodes[" + std::to_string(i) + "].nodeId", "empty");
  }
  for (std::size_t i = 0; i < order.edges.size() && r.ok(); ++i) {
    const Edge& e = order.edges[i];
    const std::string p = "edges[" + std::to_string(i) + "].";
    if (e.sequence_id != order.nodes[i].sequence_id + 1)
      r.Fail(p + "sequenceId", "expected " + std::to_string(order.nodes[i].sequence_id + 1));
    else if (e.start_node_id != order.nodes[i].node_id)
      r.Fail(p + "startNodeId", "is not " + order.nodes[i].node_id);
    else if (e.end_node_id != order.nodes[i + 1].node_id)
      r.Fail(p + "endNodeId", "is not " + order.nodes[i + 1].node_id);
  }
  bool horizon = false;
  for (std::size_t i = 0; i < order.nodes.size() && r.ok(); ++i) {
    if (!order.nodes[i].released) horizon = true;
    if (horizon && order.nodes[i].released)
      r.Fail("nodes[" + std::to_string(i) + "].released", "a released node after the horizon");
    if (i < order.edges.size() && order.edges[i].released &&
        !(order.nodes[i].released && order.nodes[i + 1].released))
      r.Fail("edges[" + std::to_string(i) + "].released", "released between unreleased nodes");
  }
  if (r.ok() && !order.nodes.front().released)
    r.Fail("nodes[0].released", "the first node must be released");
  if (!r.ok()) {
    out.error = ValidationError(r, "orderId", order.order_id);
    if (!order.order_id.empty())
      out.error.references.push_back(
          {"orderUpdateId", std::to_string(order.order_update_id)});
    return out;
  }
  out.message = std::move(order);
  return out;
}

Parsed<InstantActions> ParseInstantActions(std::string_view json) {
  Parsed<InstantActions> out;
  Json::Value o;
  Reader r;
  if (!OpenMessage(json, &o, &r, &out.error)) return out;
  InstantActions ia;
  ia.header = ReadHeader(r, o);
  ia.actions = ReadActions(r, r.Array(o, "actions", ""), "actions");
  if (!r.ok()) {
    out.error = ValidationError(r, "", "");
    return out;
  }
  out.message = std::move(ia);
  return out;
}

std::string StateJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                      const RobotState& s) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  o["orderId"] = s.order_id;
  o["orderUpdateId"] = Json::Int64(s.order_update_id);
  o["lastNodeId"] = s.last_node_id;
  o["lastNodeSequenceId"] = Json::Int64(s.last_node_sequence_id);
  Json::Value nodes(Json::arrayValue);
  for (const NodeState& n : s.node_states) {
    Json::Value j(Json::objectValue);
    j["nodeId"] = n.node_id;
    j["sequenceId"] = Json::Int64(n.sequence_id);
    j["released"] = n.released;
    if (!n.description.empty()) j["nodeDescription"] = n.description;
    if (n.position) j["nodePosition"] = PositionJson(*n.position);
    nodes.append(j);
  }
  o["nodeStates"] = nodes;
  Json::Value edges(Json::arrayValue);
  for (const EdgeState& e : s.edge_states) {
    Json::Value j(Json::objectValue);
    j["edgeId"] = e.edge_id;
    j["sequenceId"] = Json::Int64(e.sequence_id);
    j["released"] = e.released;
    edges.append(j);
  }
  o["edgeStates"] = edges;
  o["agvPosition"] = AgvPositionJson(s);
  o["velocity"] = VelocityJson(s);
  o["driving"] = s.driving;
  o["paused"] = s.paused;
  o["newBaseRequest"] = s.new_base_request;
  if (s.distance_since_last_node_m >= 0.0)
    o["distanceSinceLastNode"] = Milli(s.distance_since_last_node_m);
  Json::Value actions(Json::arrayValue);
  for (const ActionState& a : s.action_states) {
    Json::Value j(Json::objectValue);
    j["actionId"] = a.action_id;
    if (!a.action_type.empty()) j["actionType"] = a.action_type;
    j["actionStatus"] = a.status;
    if (!a.result_description.empty()) j["resultDescription"] = a.result_description;
    actions.append(j);
  }
  o["actionStates"] = actions;
  Json::Value battery(Json::objectValue);
  battery["batteryCharge"] = Milli(s.battery_charge_percent);
  battery["batteryVoltage"] = Milli(s.battery_voltage_v);
  battery["charging"] = s.charging;
  if (s.reach_m >= 0.0) battery["reach"] = Json::Int64(std::llround(s.reach_m));
  o["batteryState"] = battery;
  o["operatingMode"] = s.operating_mode;
  Json::Value errors(Json::arrayValue);
  for (const Error& e : s.errors) errors.append(ErrorJson(e));
  o["errors"] = errors;
  Json::Value info(Json::arrayValue);
  for (const Information& i : s.information) {
    Json::Value j(Json::objectValue);
    j["infoType"] = i.type;
    j["infoLevel"] = i.level;
    if (!i.description.empty()) j["infoDescription"] = i.description;
    info.append(j);
  }
  o["information"] = info;
  o["loads"] = Json::Value(Json::arrayValue);
  Json::Value safety(Json::objectValue);
  safety["eStop"] = s.e_stop;
  safety["fieldViolation"] = s.field_violation;
  o["safetyState"] = safety;
  return Write(o);
}

std::string ConnectionJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                           std::string_view connection_state) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  o["connectionState"] = std::string(connection_state);
  return Write(o);
}

std::string FactsheetJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                          const VehicleDescription& v) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  Json::Value type(Json::objectValue);
  type["seriesName"] = v.series_name;
  if (!v.series_description.empty()) type["seriesDescription"] = v.series_description;
  type["agvKinematic"] = v.agv_kinematic;
  type["agvClass"] = v.agv_class;
  type["maxLoadMass"] = v.max_load_kg;
  Json::Value loc(Json::arrayValue), nav(Json::arrayValue);
  for (const std::string& s : v.localization_types) loc.append(s);
  for (const std::string& s : v.navigation_types) nav.append(s);
  type["localizationTypes"] = loc;
  type["navigationTypes"] = nav;
  o["typeSpecification"] = type;
  Json::Value phys(Json::objectValue);
  phys["speedMin"] = v.speed_min_mps;
  phys["speedMax"] = v.speed_max_mps;
  phys["accelerationMax"] = v.acceleration_max_mps2;
  phys["decelerationMax"] = v.deceleration_max_mps2;
  phys["heightMax"] = v.height_m;
  phys["width"] = v.width_m;
  phys["length"] = v.length_m;
  o["physicalParameters"] = phys;
  Json::Value limits(Json::objectValue);
  Json::Value strings(Json::objectValue);
  strings["idLen"] = 128;
  strings["msgLen"] = 1 << 20;
  limits["maxStringLens"] = strings;
  Json::Value arrays(Json::objectValue);
  arrays["order.nodes"] = 64;
  arrays["order.edges"] = 63;
  arrays["instantActions"] = 16;
  limits["maxArrayLens"] = arrays;
  Json::Value timing(Json::objectValue);
  timing["minOrderInterval"] = 0.1;
  timing["minStateInterval"] = 0.1;
  timing["defaultStateInterval"] = 1.0;
  timing["visualizationInterval"] = 1.0;
  limits["timing"] = timing;
  o["protocolLimits"] = limits;
  Json::Value features(Json::objectValue);
  Json::Value optional(Json::arrayValue);
  for (const char* p : {"order.nodes.nodePosition", "order.edges.maxSpeed"}) {
    Json::Value j(Json::objectValue);
    j["parameter"] = p;
    j["support"] = "SUPPORTED";
    optional.append(j);
  }
  features["optionalParameters"] = optional;
  Json::Value actions(Json::arrayValue);
  for (const char* a : {"cancelOrder", "startPause", "stopPause", "stateRequest",
                        "factsheetRequest"}) {
    Json::Value j(Json::objectValue);
    j["actionType"] = a;
    Json::Value scopes(Json::arrayValue);
    scopes.append("INSTANT");
    j["actionScopes"] = scopes;
    actions.append(j);
  }
  features["agvActions"] = actions;
  o["protocolFeatures"] = features;
  Json::Value geometry(Json::objectValue);
  Json::Value envelope(Json::objectValue);
  envelope["set"] = "base";
  Json::Value polygon(Json::arrayValue);
  for (const auto& [x, y] : {std::pair{0.5, 0.5}, {0.5, -0.5}, {-0.5, -0.5}, {-0.5, 0.5}}) {
    Json::Value p(Json::objectValue);
    p["x"] = x * v.length_m;
    p["y"] = y * v.width_m;
    polygon.append(p);
  }
  envelope["polygonPoints"] = polygon;
  Json::Value envelopes(Json::arrayValue);
  envelopes.append(envelope);
  geometry["envelopes2d"] = envelopes;
  o["agvGeometry"] = geometry;
  Json::Value load(Json::objectValue);
  load["loadPositions"] = Json::Value(Json::arrayValue);
  o["loadSpecification"] = load;
  return Write(o);
}

std::string VisualizationJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                              const RobotState& s) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  o["agvPosition"] = AgvPositionJson(s);
  o["velocity"] = VelocityJson(s);
  return Write(o);
}

std::string OrderJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                      const Order& order) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  o["orderId"] = order.order_id;
  o["orderUpdateId"] = Json::Int64(order.order_update_id);
  Json::Value nodes(Json::arrayValue);
  for (const Node& n : order.nodes) {
    Json::Value j(Json::objectValue);
    j["nodeId"] = n.node_id;
    j["sequenceId"] = Json::Int64(n.sequence_id);
    j["released"] = n.released;
    if (!n.description.empty()) j["nodeDescription"] = n.description;
    if (n.position) j["nodePosition"] = PositionJson(*n.position);
    j["actions"] = ActionsJson(n.actions);
    nodes.append(j);
  }
  o["nodes"] = nodes;
  Json::Value edges(Json::arrayValue);
  for (const Edge& e : order.edges) {
    Json::Value j(Json::objectValue);
    j["edgeId"] = e.edge_id;
    j["sequenceId"] = Json::Int64(e.sequence_id);
    j["released"] = e.released;
    j["startNodeId"] = e.start_node_id;
    j["endNodeId"] = e.end_node_id;
    if (e.max_speed_mps) j["maxSpeed"] = *e.max_speed_mps;
    j["actions"] = ActionsJson(e.actions);
    edges.append(j);
  }
  o["edges"] = edges;
  return Write(o);
}

std::string InstantActionsJson(const Identity& id, std::int64_t header_id, std::int64_t unix_us,
                               const std::vector<Action>& actions) {
  Json::Value o = HeaderJson(id, header_id, unix_us);
  o["actions"] = ActionsJson(actions);
  return Write(o);
}

}  // namespace autopilot::fleet
