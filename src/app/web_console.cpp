#include "web_console.hpp"

#include <json/reader.h>
#include <json/writer.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "autopilot/core/wall_clock.hpp"
#include "autopilot/safety/supervisor_node.hpp"
#include "web_assets.hpp"

namespace autopilot::app {
namespace {

telemetry::WebResponse Reply(int status, const Json::Value& v) {
  Json::StreamWriterBuilder b;
  b["indentation"] = "";
  return {status, "application/json", Json::writeString(b, v) + "\n"};
}

telemetry::WebResponse Error(int status, const std::string& why) {
  Json::Value v(Json::objectValue);
  v["ok"] = false;
  v["error"] = why;
  return Reply(status, v);
}

std::string ContentType(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".js") return "text/javascript";
  if (ext == ".css") return "text/css";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".html") return "text/html; charset=utf-8";
  return "application/octet-stream";
}

// The site as GeoJSON: buildings (polygons), ways with a highway tag (lines), named places.
std::string SiteGeoJson(const mapping::RoutingMap& m, const mapping::GeoOrigin& origin) {
  Json::Value fc(Json::objectValue);
  fc["type"] = "FeatureCollection";
  fc["origin"]["lat"] = origin.lat_deg;
  fc["origin"]["lon"] = origin.lon_deg;
  Json::Value& features = fc["features"] = Json::Value(Json::arrayValue);
  for (const mapping::OsmWay& way : m.map.ways) {
    const std::string* building = mapping::FindTag(way.tags, "building");
    const std::string* highway = mapping::FindTag(way.tags, "highway");
    if (building == nullptr && highway == nullptr) continue;
    Json::Value coords(Json::arrayValue);
    for (std::int64_t id : way.node_ids) {
      const mapping::OsmNode* n = m.map.FindNode(id);
      if (n == nullptr) continue;
      Json::Value c(Json::arrayValue);
      c.append(n->lon_deg);
      c.append(n->lat_deg);
      coords.append(c);
    }
    if (coords.size() < 2) continue;
    Json::Value f(Json::objectValue);
    f["type"] = "Feature";
    if (building != nullptr && coords.size() >= 4) {
      f["geometry"]["type"] = "Polygon";
      f["geometry"]["coordinates"].append(coords);
      f["properties"]["kind"] = "building";
    } else if (highway != nullptr) {
      f["geometry"]["type"] = "LineString";
      f["geometry"]["coordinates"] = coords;
      f["properties"]["kind"] = "way";
      f["properties"]["highway"] = *highway;
    } else {
      continue;
    }
    if (const std::string* name = mapping::FindTag(way.tags, "name")) f["properties"]["name"] = *name;
    features.append(f);
  }
  if (m.places) {
    for (const mapping::Place& p : m.places->places()) {
      if (p.name.empty()) continue;
      Json::Value f(Json::objectValue);
      f["type"] = "Feature";
      f["geometry"]["type"] = "Point";
      f["geometry"]["coordinates"].append(p.lon_deg);
      f["geometry"]["coordinates"].append(p.lat_deg);
      f["properties"]["kind"] = "place";
      f["properties"]["name"] = p.name;
      f["properties"]["label"] = p.label;
      features.append(f);
    }
  }
  Json::StreamWriterBuilder b;
  b["indentation"] = "";
  return Json::writeString(b, fc);
}

bool ParseBody(const std::string& body, Json::Value* out) {
  std::string errors;
  std::istringstream in(body);
  return Json::parseFromStream(Json::CharReaderBuilder(), in, out, &errors) && out->isObject();
}

}  // namespace

core::StatusOr<std::unique_ptr<WebConsole>> WebConsole::Create(
    const WebConsoleOptions& options, const mapping::RoutingMap& map,
    const mapping::GeoOrigin& origin, const core::Clock& clock,
    core::FifoChannel<autopilot::estop_t>* estops,
    core::FifoChannel<autopilot::operator_command_t>* commands) {
  std::unique_ptr<WebConsole> c(new WebConsole());
  c->options_ = options;
  c->clock_ = &clock;
  c->estops_ = estops;
  c->commands_ = commands;
  c->site_geojson_ = SiteGeoJson(map, origin);
  if (!options.token_file.empty()) {
    // The same rules as the operator key: hex, a file only its owner can read.
    auto token = safety::HmacKey::LoadFile(options.token_file);
    if (!token.ok()) return core::InvalidArgumentError("web.token_file: " + token.status().message());
    for (std::uint8_t b : token->bytes()) {
      static constexpr char kHex[] = "0123456789abcdef";
      c->token_ += kHex[b >> 4];
      c->token_ += kHex[b & 15];
    }
  }
  if (!options.operator_key_file.empty()) {
    auto key = safety::HmacKey::LoadFile(options.operator_key_file);
    if (!key.ok()) {
      return core::InvalidArgumentError("safety.operator_key_file: " + key.status().message());
    }
    c->key_.emplace(std::move(key).value());
  }
  return c;
}

bool WebConsole::Authorised(const telemetry::WebRequest& request) const {
  if (token_.empty()) return false;
  const std::string prefix = "Bearer ";
  if (request.authorization.rfind(prefix, 0) != 0) return false;
  std::string given = request.authorization.substr(prefix.size());
  for (char& ch : given) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (given.size() != token_.size()) return false;
  unsigned diff = 0;  // every byte compared: the time says nothing about where it differs
  for (std::size_t i = 0; i < given.size(); ++i)
    diff |= static_cast<unsigned>(given[i] ^ token_[i]);
  return diff == 0;
}

telemetry::WebResponse WebConsole::Command(const std::string& command,
                                           const std::string& argument) {
  if (!key_) return Error(503, "this robot has no operator key (safety.operator_key_file)");
  // The wall clock in microseconds signs it and counts it (strictly increasing), as
  // `autopilot command` does.
  std::int64_t now_us = core::UnixNowUs();
  now_us = std::max(now_us, last_counter_ + 1);
  last_counter_ = now_us;
  commands_->Publish(clock_->NowUs(), safety::SignedCommandMessage(
                                          *key_, {command, argument, now_us, now_us, ""}));
  Json::Value v(Json::objectValue);
  v["ok"] = true;
  v["command"] = command;
  v["argument"] = argument;
  v["counter"] = static_cast<Json::Int64>(now_us);
  return Reply(200, v);
}

telemetry::WebResponse WebConsole::Handle(const telemetry::WebRequest& q) {
  const std::string path = q.path.substr(0, q.path.find('?'));
  if (q.method == "GET") {
    if (path == "/" || path == "/index.html") return {200, "text/html; charset=utf-8", WebPage()};
    if (path == "/api/site") return {200, "application/geo+json", site_geojson_};
    if (path == "/api/config") {
      Json::Value v(Json::objectValue);
      v["can_send"] = !token_.empty() && key_.has_value();
      return Reply(200, v);
    }
    if (path.rfind("/leaflet/", 0) == 0 && path.find("..") == std::string::npos) {
      const std::string file = options_.leaflet_dir + "/" + path.substr(9);
      std::ifstream in(file, std::ios::binary);
      if (!in) return Error(404, "no " + file + " (apt install libjs-leaflet)");
      std::ostringstream s;
      s << in.rdbuf();
      return {200, ContentType(file), s.str()};
    }
    return Error(404, "no " + path);
  }
  if (q.method != "POST") return Error(405, q.method + " " + path);
  Json::Value body;
  if (!ParseBody(q.body.empty() ? "{}" : q.body, &body)) return Error(400, "the body is not JSON");
  if (path == "/api/estop") {
    const bool engage = !body.isMember("engage") || body["engage"].asBool();
    if (engage) {  // always taken: stopping needs no credential
      autopilot::estop_t e{};
      e.engage = true;
      e.source = "web page";
      estops_->Publish(clock_->NowUs(), e);
      ++estops_count_;
      Json::Value v(Json::objectValue);
      v["ok"] = true;
      return Reply(200, v);
    }
    if (!Authorised(q)) {
      ++refused_;
      return Error(401, "releasing the e-stop needs the operator's token");
    }
    autopilot::estop_t e{};
    e.engage = false;
    e.source = "web page";
    estops_->Publish(clock_->NowUs(), e);
    return Command("resume", "");
  }
  if (path == "/api/goal" || path == "/api/resume") {
    if (!Authorised(q)) {
      ++refused_;
      return Error(401, "sending the robot needs the operator's token");
    }
    if (path == "/api/resume") return Command("resume", "");
    const std::string goal = body["goal"].asString();
    if (goal.empty()) return Error(400, "no goal: {\"goal\": \"a place\" or \"lat,lon\"}");
    auto r = Command("goal", goal);
    if (r.status == 200) ++goals_;
    return r;
  }
  return Error(404, "no " + path);
}

WebConsoleCounters WebConsole::counters() const {
  return {goals_.load(), estops_count_.load(), refused_.load()};
}

}  // namespace autopilot::app
