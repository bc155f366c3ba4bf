#include "autopilot/telemetry/foxglove_view.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

#include "autopilot/telemetry/lcm_types.hpp"

namespace autopilot::telemetry {
namespace {

Json::Value Timestamp(std::int64_t t_us) {
  Json::Value t(Json::objectValue);
  const std::int64_t us = std::max<std::int64_t>(0, t_us);
  t["sec"] = static_cast<Json::UInt>(us / 1'000'000);
  t["nsec"] = static_cast<Json::UInt>((us % 1'000'000) * 1000);
  return t;
}

Json::Value Vec3(double x, double y, double z) {
  Json::Value v(Json::objectValue);
  v["x"] = x;
  v["y"] = y;
  v["z"] = z;
  return v;
}

Json::Value YawQuaternion(double yaw) {
  Json::Value q(Json::objectValue);
  q["x"] = 0.0;
  q["y"] = 0.0;
  q["z"] = std::sin(0.5 * yaw);
  q["w"] = std::cos(0.5 * yaw);
  return q;
}

Json::Value Pose2d(double x, double y, double yaw) {
  Json::Value p(Json::objectValue);
  p["position"] = Vec3(x, y, 0.0);
  p["orientation"] = YawQuaternion(yaw);
  return p;
}

Json::Value Color(double r, double g, double b, double a) {
  Json::Value c(Json::objectValue);
  c["r"] = r;
  c["g"] = g;
  c["b"] = b;
  c["a"] = a;
  return c;
}

std::int64_t SampleTime(const Json::Value& lcm) { return lcm["header"]["sample_time_us"].asInt64(); }

Json::Value LocationFix(std::int64_t t_us, const std::string& frame, double lat, double lon,
                        double alt, double var_e, double cov_en, double var_n, double var_u,
                        int covariance_type) {
  Json::Value m(Json::objectValue);
  m["timestamp"] = Timestamp(t_us);
  m["frame_id"] = frame;
  m["latitude"] = lat;
  m["longitude"] = lon;
  m["altitude"] = alt;
  Json::Value c(Json::arrayValue);
  for (double v : {var_e, cov_en, 0.0, cov_en, var_n, 0.0, 0.0, 0.0, var_u}) c.append(v);
  m["position_covariance"] = c;
  m["position_covariance_type"] = covariance_type;
  return m;
}

// A SceneUpdate with one entity of one line strip, or a deletion of the entity when the path is
// empty.
Json::Value LineScene(std::int64_t t_us, const std::string& frame, const std::string& id,
                      const Json::Value& xs, const Json::Value& ys, const Json::Value& color,
                      double thickness_m) {
  Json::Value update(Json::objectValue);
  update["deletions"] = Json::Value(Json::arrayValue);
  update["entities"] = Json::Value(Json::arrayValue);
  if (xs.size() < 2) {
    Json::Value d(Json::objectValue);
    d["timestamp"] = Timestamp(t_us);
    d["type"] = 0;  // MATCHING_ID
    d["id"] = id;
    update["deletions"].append(d);
    return update;
  }
  Json::Value line(Json::objectValue);
  line["type"] = 0;  // LINE_STRIP
  line["pose"] = Pose2d(0.0, 0.0, 0.0);
  line["thickness"] = thickness_m;
  line["scale_invariant"] = false;
  Json::Value points(Json::arrayValue);
  for (Json::ArrayIndex i = 0; i < xs.size() && i < ys.size(); ++i)
    points.append(Vec3(xs[i].asDouble(), ys[i].asDouble(), 0.05));
  line["points"] = points;
  line["color"] = color;
  line["colors"] = Json::Value(Json::arrayValue);
  line["indices"] = Json::Value(Json::arrayValue);
  Json::Value e(Json::objectValue);
  e["timestamp"] = Timestamp(t_us);
  e["frame_id"] = frame;
  e["id"] = id;
  e["lifetime"] = Timestamp(0);  // forever, until replaced
  e["frame_locked"] = false;
  e["metadata"] = Json::Value(Json::arrayValue);
  for (const char* k : {"arrows", "cubes", "spheres", "cylinders", "triangles", "texts", "models"})
    e[k] = Json::Value(Json::arrayValue);
  e["lines"].append(line);
  update["entities"].append(e);
  return update;
}

Json::Value LogMessage(std::int64_t t_us, int level, const std::string& name,
                       const std::string& text) {
  Json::Value m(Json::objectValue);
  m["timestamp"] = Timestamp(t_us);
  m["level"] = level;  // 2 INFO, 3 WARNING, 4 ERROR
  m["message"] = text;
  m["name"] = name;
  m["file"] = "";
  m["line"] = 0;
  return m;
}

// JSON Schema pieces for what the view writes (the fields of Foxglove's well-known schemas).
Json::Value Type(const char* t) {
  Json::Value v(Json::objectValue);
  v["type"] = t;
  return v;
}
Json::Value Object(const std::vector<std::pair<std::string, Json::Value>>& props) {
  Json::Value o = Type("object");
  o["properties"] = Json::Value(Json::objectValue);
  for (const auto& [k, v] : props) o["properties"][k] = v;
  return o;
}
Json::Value Array(const Json::Value& items) {
  Json::Value a = Type("array");
  a["items"] = items;
  return a;
}
Json::Value TimeSchema() { return Object({{"sec", Type("integer")}, {"nsec", Type("integer")}}); }
Json::Value Vec3Schema() {
  return Object({{"x", Type("number")}, {"y", Type("number")}, {"z", Type("number")}});
}
Json::Value QuatSchema() {
  return Object(
      {{"x", Type("number")}, {"y", Type("number")}, {"z", Type("number")}, {"w", Type("number")}});
}
Json::Value PoseSchema() { return Object({{"position", Vec3Schema()}, {"orientation", QuatSchema()}}); }
Json::Value ColorSchema() {
  return Object(
      {{"r", Type("number")}, {"g", Type("number")}, {"b", Type("number")}, {"a", Type("number")}});
}

const std::map<std::string, Json::Value>& Schemas() {
  static const std::map<std::string, Json::Value> schemas = [] {
    std::map<std::string, Json::Value> s;
    s["foxglove.LocationFix"] = Object({{"timestamp", TimeSchema()},
                                        {"frame_id", Type("string")},
                                        {"latitude", Type("number")},
                                        {"longitude", Type("number")},
                                        {"altitude", Type("number")},
                                        {"position_covariance", Array(Type("number"))},
                                        {"position_covariance_type", Type("integer")}});
    s["foxglove.FrameTransforms"] = Object(
        {{"transforms", Array(Object({{"timestamp", TimeSchema()},
                                      {"parent_frame_id", Type("string")},
                                      {"child_frame_id", Type("string")},
                                      {"translation", Vec3Schema()},
                                      {"rotation", QuatSchema()}}))}});
    s["foxglove.LaserScan"] = Object({{"timestamp", TimeSchema()},
                                      {"frame_id", Type("string")},
                                      {"pose", PoseSchema()},
                                      {"start_angle", Type("number")},
                                      {"end_angle", Type("number")},
                                      {"ranges", Array(Type("number"))},
                                      {"intensities", Array(Type("number"))}});
    Json::Value data = Type("string");
    data["contentEncoding"] = "base64";
    s["foxglove.Grid"] = Object(
        {{"timestamp", TimeSchema()},
         {"frame_id", Type("string")},
         {"pose", PoseSchema()},
         {"column_count", Type("integer")},
         {"cell_size", Object({{"x", Type("number")}, {"y", Type("number")}})},
         {"row_stride", Type("integer")},
         {"cell_stride", Type("integer")},
         {"fields", Array(Object({{"name", Type("string")},
                                  {"offset", Type("integer")},
                                  {"type", Type("integer")}}))},
         {"data", data}});
    const Json::Value line = Object({{"type", Type("integer")},
                                     {"pose", PoseSchema()},
                                     {"thickness", Type("number")},
                                     {"scale_invariant", Type("boolean")},
                                     {"points", Array(Vec3Schema())},
                                     {"color", ColorSchema()},
                                     {"colors", Array(ColorSchema())},
                                     {"indices", Array(Type("integer"))}});
    const Json::Value cube =
        Object({{"pose", PoseSchema()}, {"size", Vec3Schema()}, {"color", ColorSchema()}});
    s["foxglove.SceneUpdate"] = Object(
        {{"deletions", Array(Object({{"timestamp", TimeSchema()},
                                     {"type", Type("integer")},
                                     {"id", Type("string")}}))},
         {"entities", Array(Object({{"timestamp", TimeSchema()},
                                    {"frame_id", Type("string")},
                                    {"id", Type("string")},
                                    {"lifetime", TimeSchema()},
                                    {"frame_locked", Type("boolean")},
                                    {"lines", Array(line)},
                                    {"cubes", Array(cube)}}))}});
    s["foxglove.CompressedImage"] = Object({{"timestamp", TimeSchema()},
                                            {"frame_id", Type("string")},
                                            {"data", data},
                                            {"format", Type("string")}});
    s["foxglove.Log"] = Object({{"timestamp", TimeSchema()},
                                {"level", Type("integer")},
                                {"message", Type("string")},
                                {"name", Type("string")},
                                {"file", Type("string")},
                                {"line", Type("integer")}});
    for (auto& [name, schema] : s) {
      schema["title"] = name;
      schema["$schema"] = "https://json-schema.org/draft/2020-12/schema";
    }
    return s;
  }();
  return schemas;
}

}  // namespace

const std::vector<std::pair<std::string, std::string>>& FoxgloveView::Topics() {
  static const std::vector<std::pair<std::string, std::string>> topics = {
      {"/gnss", "foxglove.LocationFix"},       {"/estimate", "foxglove.LocationFix"},
      {"/tf", "foxglove.FrameTransforms"},     {"/scan", "foxglove.LaserScan"},
      {"/costmap", "foxglove.Grid"},           {"/route", "foxglove.SceneUpdate"},
      {"/local_path", "foxglove.SceneUpdate"}, {"/robot", "foxglove.SceneUpdate"},
      {"/log", "foxglove.Log"},
  };
  return topics;
}

Json::Value FoxgloveView::CompressedImage(std::int64_t t_us, const std::string& frame_id,
                                          const std::string& format,
                                          const std::vector<std::uint8_t>& bytes) {
  Json::Value m(Json::objectValue);
  m["timestamp"] = Timestamp(t_us);
  m["frame_id"] = frame_id;
  m["data"] = Base64(bytes);
  m["format"] = format;
  return m;
}

Json::Value FoxgloveView::Schema(const std::string& schema) {
  const auto it = Schemas().find(schema);
  return it == Schemas().end() ? Json::Value() : it->second;
}

std::vector<FoxgloveMessage> FoxgloveView::From(const std::string& channel,
                                                const Json::Value& lcm) {
  std::vector<FoxgloveMessage> out;
  const std::int64_t t = SampleTime(lcm);
  if (channel == "GNSS_FIX") {
    if (!lcm["has_fix"].asBool()) return out;
    // The HDOP times a typical single-frequency range error (~2.5 m, 1 sigma) per axis; the
    // vertical at twice that: an approximation, said so by the covariance type.
    const double hdop = lcm["hdop"].asDouble();
    const double sigma = (hdop > 0.0 ? hdop : 1.0) * 2.5;
    out.push_back({"/gnss", "foxglove.LocationFix",
                   LocationFix(t, "gnss", lcm["lat_deg"].asDouble(), lcm["lon_deg"].asDouble(),
                               lcm["alt_msl_m"].asDouble(), sigma * sigma, 0.0, sigma * sigma,
                               4.0 * sigma * sigma, 1)});
  } else if (channel == "POSE_ESTIMATE") {
    if (!lcm["position_initialised"].asBool()) return out;
    const Json::Value& c = lcm["covariance"];
    out.push_back({"/estimate", "foxglove.LocationFix",
                   LocationFix(t, "base_link", lcm["lat_deg"].asDouble(),
                               lcm["lon_deg"].asDouble(), 0.0, c[0].asDouble(), c[1].asDouble(),
                               c[4].asDouble(), 0.0, 3)});
    // map -> odom = map<-base_link composed with the inverse of odom<-base_link (2D).
    const double x = lcm["x_m"].asDouble(), y = lcm["y_m"].asDouble();
    const double yaw = lcm["yaw_rad"].asDouble();
    const double ox = lcm["odom_x_m"].asDouble(), oy = lcm["odom_y_m"].asDouble();
    const double oyaw = lcm["odom_yaw_rad"].asDouble();
    const double myaw = yaw - oyaw;
    const double mx = x - (std::cos(myaw) * ox - std::sin(myaw) * oy);
    const double my = y - (std::sin(myaw) * ox + std::cos(myaw) * oy);
    auto transform = [&](const char* parent, const char* child, const Json::Value& translation,
                         const Json::Value& rotation) {
      Json::Value f(Json::objectValue);
      f["timestamp"] = Timestamp(t);
      f["parent_frame_id"] = parent;
      f["child_frame_id"] = child;
      f["translation"] = translation;
      f["rotation"] = rotation;
      return f;
    };
    const Options& o = options_;
    Json::Value pitch(Json::objectValue);  // about y: positive looks down
    pitch["x"] = 0.0;
    pitch["y"] = std::sin(0.5 * o.camera_pitch_rad);
    pitch["z"] = 0.0;
    pitch["w"] = std::cos(0.5 * o.camera_pitch_rad);
    Json::Value optical(Json::objectValue);  // x forward, y left, z up -> z forward, x right
    optical["x"] = -0.5;
    optical["y"] = 0.5;
    optical["z"] = -0.5;
    optical["w"] = 0.5;
    // Every message carries the sensors' frames too, so a viewer that seeks into a log (or
    // connects late) has the whole tree at once.
    Json::Value tf(Json::objectValue);
    tf["transforms"].append(transform("map", "odom", Vec3(mx, my, 0.0), YawQuaternion(myaw)));
    tf["transforms"].append(
        transform("odom", "base_link", Vec3(ox, oy, 0.0), YawQuaternion(oyaw)));
    tf["transforms"].append(
        transform("base_link", "laser", Vec3(o.lidar_x_m, 0.0, 0.0), YawQuaternion(0.0)));
    tf["transforms"].append(transform("base_link", "gnss",
                                      Vec3(o.gnss_x_m, o.gnss_y_m, o.gnss_z_m),
                                      YawQuaternion(0.0)));
    tf["transforms"].append(
        transform("base_link", "camera", Vec3(o.camera_x_m, 0.0, o.camera_z_m), pitch));
    tf["transforms"].append(transform("camera", "camera_optical", Vec3(0.0, 0.0, 0.0), optical));
    out.push_back({"/tf", "foxglove.FrameTransforms", tf});
    // The robot's box, once its frame is known.
    Json::Value update(Json::objectValue);
    update["deletions"] = Json::Value(Json::arrayValue);
    Json::Value e(Json::objectValue);
    e["timestamp"] = Timestamp(t);
    e["frame_id"] = "base_link";
    e["id"] = "robot";
    e["lifetime"] = Timestamp(0);
    e["frame_locked"] = true;
    e["metadata"] = Json::Value(Json::arrayValue);
    for (const char* k : {"arrows", "spheres", "cylinders", "lines", "triangles", "texts", "models"})
      e[k] = Json::Value(Json::arrayValue);
    Json::Value cube(Json::objectValue);
    Json::Value pose = Pose2d(0.5 * options_.length_m - options_.rear_overhang_m, 0.0, 0.0);
    pose["position"]["z"] = 0.5 * options_.height_m;
    cube["pose"] = pose;
    cube["size"] = Vec3(options_.length_m, options_.width_m, options_.height_m);
    const bool ok = lcm["converged"].asBool();
    cube["color"] = ok ? Color(0.2, 0.5, 1.0, 0.8) : Color(1.0, 0.6, 0.1, 0.8);
    e["cubes"].append(cube);
    update["entities"].append(e);
    out.push_back({"/robot", "foxglove.SceneUpdate", update});
  } else if (channel == "SCAN") {
    const Json::Value& a = lcm["angle_rad"];
    const Json::Value& r = lcm["range_m"];
    const Json::ArrayIndex n = std::min(a.size(), r.size());
    if (n == 0) return out;
    std::vector<Json::ArrayIndex> order(n);
    std::iota(order.begin(), order.end(), 0U);
    std::sort(order.begin(), order.end(), [&](Json::ArrayIndex i, Json::ArrayIndex j) {
      return a[i].asDouble() < a[j].asDouble();
    });
    Json::Value m(Json::objectValue);
    m["timestamp"] = Timestamp(t);
    m["frame_id"] = "laser";
    m["pose"] = Pose2d(0.0, 0.0, 0.0);
    m["start_angle"] = a[order.front()].asDouble();
    m["end_angle"] = a[order.back()].asDouble();
    m["ranges"] = Json::Value(Json::arrayValue);
    for (Json::ArrayIndex i : order) m["ranges"].append(r[i].asDouble());  // 0 = no return
    m["intensities"] = Json::Value(Json::arrayValue);
    out.push_back({"/scan", "foxglove.LaserScan", m});
  } else if (channel == "COSTMAP") {
    if (!lcm["header"]["valid"].asBool()) return out;
    Json::Value m(Json::objectValue);
    m["timestamp"] = Timestamp(t);
    m["frame_id"] = "odom";
    m["pose"] = Pose2d(lcm["origin_x_m"].asDouble(), lcm["origin_y_m"].asDouble(), 0.0);
    m["column_count"] = lcm["width"].asInt();
    m["cell_size"]["x"] = lcm["resolution_m"].asDouble();
    m["cell_size"]["y"] = lcm["resolution_m"].asDouble();
    m["row_stride"] = lcm["width"].asInt();
    m["cell_stride"] = 1;
    Json::Value field(Json::objectValue);
    field["name"] = "cost";
    field["offset"] = 0;
    field["type"] = 1;  // UINT8
    m["fields"].append(field);
    m["data"] = lcm["cells"];  // base64 already (LcmTypes)
    out.push_back({"/costmap", "foxglove.Grid", m});
  } else if (channel == "ROUTE") {
    out.push_back({"/route", "foxglove.SceneUpdate",
                   LineScene(t, "map", "route", lcm["x_m"], lcm["y_m"],
                             Color(0.1, 0.6, 1.0, 0.9), 0.25)});
  } else if (channel == "LOCAL_PATH") {
    out.push_back({"/local_path", "foxglove.SceneUpdate",
                   LineScene(t, "odom", "local_path", lcm["x_m"], lcm["y_m"],
                             Color(0.2, 0.9, 0.3, 0.9), 0.12)});
  } else if (channel == "SAFETY_STATUS") {
    const bool allowed = lcm["drive_allowed"].asBool();
    const std::string verdict =
        allowed ? "drive allowed (" + lcm["action"].asString() + ")"
                : "drive not allowed: " + lcm["reason"].asString() + " (" +
                      lcm["action"].asString() + ")";
    if (verdict != last_verdict_) {
      last_verdict_ = verdict;
      out.push_back({"/log", "foxglove.Log", LogMessage(t, allowed ? 2 : 3, "safety", verdict)});
    }
  } else if (channel == "MISSION_STATE") {
    const std::string state = lcm["state"].asString();
    const std::string goal = lcm["goal"].asString();
    const std::string text = "mission " + state + (goal.empty() ? "" : ": " + goal);
    if (text != last_mission_) {
      last_mission_ = text;
      const int level = state == "failed" || state == "failsafe" ? 4 : 2;
      out.push_back({"/log", "foxglove.Log", LogMessage(t, level, "mission", text)});
    }
  }
  return out;
}

}  // namespace autopilot::telemetry
