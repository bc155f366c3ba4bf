#include "autopilot/config/app_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string_view>
#include <utility>
#include <variant>

#include "autopilot/calibration/calibration_file.hpp"
#include "autopilot/core/config.hpp"
#include "config_keys.hpp"

namespace autopilot::config {

double VehicleConfig::turning_radius_m() const { return wheelbase_m / std::tan(max_steering_rad); }

std::array<sim::IrMount, 3> VehicleConfig::ir_mounts() const {
  return {{{ir_side_x_m, ir_side_y_m, ir_side_yaw_rad},
           {ir_centre_x_m, 0.0, 0.0},
           {ir_side_x_m, -ir_side_y_m, -ir_side_yaw_rad}}};
}

perception::PinholeCamera DepthCameraOf(const CameraConfig& camera, const VehicleConfig& vehicle) {
  perception::PinholeCamera c;
  const double k = camera.depth_width / 640.0;
  c.width = camera.depth_width;
  c.height = camera.depth_height;
  c.fx_px = c.fy_px = 570.0 * k;
  c.cx_px = 0.5 * (c.width - 1);
  c.cy_px = 0.5 * (c.height - 1);
  c.x_m = vehicle.camera_x_m;
  c.z_m = vehicle.camera_z_m;
  c.pitch_rad = vehicle.camera_pitch_deg * M_PI / 180.0;
  return c;
}

namespace {

using namespace keys;

template <typename... F>
struct Overloaded : F... {
  using F::operator()...;
};

// Reads `d`'s key (or `key`, when given) into its field of `c` with its declared range.
void ReadKey(core::ConfigReader& r, const KeyDecl& d, std::string_view key,
             const std::vector<core::TaskSpec>& table, AppConfig& c) {
  std::visit(Overloaded{
                 [&](Field<bool> f) { r.Read(key, &f(c)); },
                 [&](Field<int> f) {
                   r.Read(key, &f(c), static_cast<int>(d.min), static_cast<int>(d.max));
                 },
                 [&](Field<double> f) { r.Read(key, &f(c), d.min, d.max); },
                 [&](Field<std::string> f) {
                   if (d.choices.empty()) {
                     r.Read(key, &f(c));
                   } else {
                     r.ReadChoice(key, &f(c), d.choices);
                   }
                 },
                 [&](Field<std::vector<std::string>> f) { r.Read(key, &f(c)); },
                 [&](Degrees f) {
                   double deg = f.radians(c) * 180.0 / M_PI;
                   r.Read(key, &deg, d.min, d.max);
                   f.radians(c) = deg * M_PI / 180.0;
                 },
                 [&](PerTask f) {
                   const std::string_view leaf = key.substr(key.rfind('.') + 1);
                   for (const core::TaskSpec& spec : table) {
                     int* value = &(c.tasks[spec.name].*f.member);
                     r.Read("tasks." + spec.name + "." + std::string(leaf), value,
                            static_cast<int>(d.min), static_cast<int>(d.max));
                   }
                 },
                 [](Parsed) {},
             },
             d.field);
}

// The calibration tools' file: read strictly by its own reader; what the autopilot uses of it
// today is the magnetometer (the EKF's heading at rest).
core::Status ApplyCalibration(AppConfig* c) {
  auto file = core::ConfigFile::Load(c->calibration_path);
  if (!file.ok()) {
    return core::Status(file.status().code(),
                        c->path + ": calibration.file: " + file.status().message());
  }
  auto cal = calibration::ReadCalibrationFile(*file);
  if (!cal.ok()) return cal.status();
  if (const auto& m = cal->magnetometer) {
    EstimationConfig& est = c->estimation;
    for (int i = 0; i < 3; ++i) est.mag_hard_iron_ut[i] = m->hard_iron_ut[i];
    for (int i = 0; i < 9; ++i) est.mag_soft_iron[i] = m->soft_iron(i / 3, i % 3);
    if (m->field_strength_ut > 0.0) est.ekf.mag_expected_norm_ut = m->field_strength_ut;
    est.use_magnetometer = true;
    est.ekf.use_magnetometer = true;
    est.ekf.mag_initialises_heading = true;
  }
  return core::Status::Ok();
}

// "0.45", "240", "1e5": a number as the doc shows it.
std::string FormatNumber(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e15) {
    long long n = static_cast<long long>(v);
    int zeros = 0;
    while (n != 0 && n % 10 == 0) {
      n /= 10;
      ++zeros;
    }
    if (zeros >= 4 && n > -10 && n < 10) return std::to_string(n) + "e" + std::to_string(zeros);
    return std::to_string(static_cast<long long>(v));
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

// The value of `d`'s field in `c`, as TOML.
std::string ValueOf(const KeyDecl& d, AppConfig& c) {
  std::string out;
  std::visit(Overloaded{
                 [&](Field<bool> f) { out = f(c) ? "true" : "false"; },
                 [&](Field<int> f) { out = std::to_string(f(c)); },
                 [&](Field<double> f) { out = FormatNumber(f(c)); },
                 [&](Field<std::string> f) { out = Quoted(f(c)); },
                 [&](Field<std::vector<std::string>> f) {
                   std::string list;
                   for (const auto& s : f(c)) list += (list.empty() ? "" : ", ") + Quoted(s);
                   out = "[" + list + "]";
                 },
                 [&](Degrees f) { out = FormatNumber(f.radians(c) * 180.0 / M_PI); },
                 [&](PerTask) { out = "the task table's"; },
                 [&](Parsed p) { out = p.value(c); },
             },
             d.field);
  return out;
}

ConfigKeyDoc DocOf(const KeyDecl& d) {
  AppConfig c;  // the defaults
  ConfigKeyDoc doc{d.key, d.unit, "-", ValueOf(d, c), d.doc};
  const bool numeric = std::holds_alternative<Field<int>>(d.field) ||
                       std::holds_alternative<Field<double>>(d.field) ||
                       std::holds_alternative<Degrees>(d.field) ||
                       std::holds_alternative<PerTask>(d.field);
  if (numeric) doc.range = "[" + FormatNumber(d.min) + ", " + FormatNumber(d.max) + "]";
  if (!d.choices.empty()) {
    std::string list;
    for (const auto& s : d.choices) list += (list.empty() ? "" : ", ") + s;
    doc.range = "{" + list + "}";
  }
  return doc;
}

}  // namespace

core::StatusOr<AppConfig> LoadAppConfig(const std::string& path,
                                        const std::vector<core::TaskSpec>& table) {
  auto file = core::ConfigFile::Load(path);
  if (!file.ok()) return file.status();
  core::ConfigReader r(*file);
  AppConfig c;
  c.path = path;
  c.files = file->files();
  for (const core::TaskSpec& spec : table) c.tasks[spec.name] = {spec.priority, spec.cpu};
  for (const KeyDecl& d : Declarations()) ReadKey(r, d, d.key, table, c);

  // A key under its old name: refused naming the new one (read into a copy, so that it is not
  // also reported as unknown).
  for (const auto& [old_key, new_key] : MovedKeys()) {
    if (!r.Has(old_key)) continue;
    for (const KeyDecl& d : Declarations()) {
      if (d.key != new_key) continue;
      AppConfig ignored;
      ReadKey(r, d, old_key, table, ignored);
      r.AddError(old_key, "has moved to '" + std::string(new_key) + "'");
    }
  }

  // A path in the config is relative to the folder of the file that sets it (an overlay's or
  // the file under it); a default one to the config file's.
  const auto resolve = [&](const char* key, const std::string& p) {
    const std::filesystem::path base = std::filesystem::path(r.FileOf(key)).parent_path();
    return p.empty() || std::filesystem::path(p).is_absolute()
               ? p
               : (base / p).lexically_normal().string();
  };
  c.site_path = resolve("site.settings", c.site_path);
  c.camera.segmentation_model = resolve("camera.segmentation_model", c.camera.segmentation_model);
  c.camera.folder = resolve("camera.folder", c.camera.folder);
  c.operator_key_file = resolve("safety.operator_key_file", c.operator_key_file);
  c.web.token_file = resolve("web.token_file", c.web.token_file);
  for (auto [key, fleet_path] : {std::pair{"fleet.ca_file", &c.fleet.ca_file},
                                 {"fleet.cert_file", &c.fleet.cert_file},
                                 {"fleet.key_file", &c.fleet.key_file},
                                 {"fleet.credentials_file", &c.fleet.credentials_file}}) {
    *fleet_path = resolve(key, *fleet_path);
  }
  if (c.fleet.enabled && c.fleet.serial.empty())
    r.AddError("fleet.serial", "fleet.enabled needs the robot's serial number");
  if (c.fleet.enabled && c.fleet.ca_file.empty() && !c.fleet.insecure) {
    r.AddError("fleet.ca_file",
               "a broker without TLS is refused: set fleet.ca_file, or fleet.insecure = true");
  }
  c.calibration_path = resolve("calibration.file", c.calibration_path);
  c.estimation.lidar_map = resolve("estimation.lidar_map", c.estimation.lidar_map);
  if ((c.estimation.map_source == "lidar-map" || c.estimation.map_source == "both") &&
      c.estimation.lidar_map.empty()) {
    r.AddError("estimation.map_source",
               "\"" + c.estimation.map_source + "\" needs estimation.lidar_map (a map.yaml)");
  }

  sim::SimulationOptions& so = c.sim;
  so.site_path = c.site_path;
  so.gnss.time_known_s = std::min(so.gnss.time_known_s, so.gnss.time_to_first_fix_s);
  if (c.camera.source == "folder" && c.camera.folder.empty())
    r.AddError("camera.folder", "camera.source = \"folder\" needs the recording's folder");
  std::vector<std::string> script;
  r.Read("sim.script", &script);
  for (const std::string& line : script) {
    std::istringstream in(line);
    ScriptSegment seg;
    std::string extra;
    if (!(in >> seg.duration_s >> seg.speed_mps >> seg.steering_rad) || (in >> extra) ||
        !(seg.duration_s > 0) || std::abs(seg.speed_mps) > 5 || std::abs(seg.steering_rad) > 1) {
      r.AddError(
          "sim.script",
          "segment \"" + line +
              "\" must be \"duration_s speed_mps steering_rad\" (duration > 0, |speed| <= 5, "
              "|steering| <= 1)");
      continue;
    }
    c.script.push_back(seg);
  }

  EstimationConfig& est = c.estimation;
  est.ekf.use_magnetometer = est.use_magnetometer;
  NavigationConfig& nav = c.navigation;
  const VehicleConfig& v = c.vehicle;
  if (!(v.rear_overhang_m < v.length_m))
    r.AddError("vehicle.rear_overhang_m", "must be less than vehicle.length_m");
  // The simulator's car is the vehicle.
  so.vehicle.wheelbase_m = v.wheelbase_m;
  so.vehicle.length_m = v.length_m;
  so.vehicle.width_m = v.width_m;
  so.vehicle.rear_overhang_m = v.rear_overhang_m;
  so.vehicle.max_steering_rad = v.max_steering_rad;
  so.vehicle.steering_slew_radps = v.steering_rate_radps;
  so.vehicle.max_speed_mps = v.max_speed_mps;
  so.lidar_ahead_m = v.lidar_x_m;
  so.antenna_height_m = v.gnss_antenna_z_m;
  so.antenna_x_m = v.gnss_antenna_x_m;
  so.antenna_y_m = v.gnss_antenna_y_m;
  est.ekf.gnss_antenna_x_m = v.gnss_antenna_x_m;
  est.ekf.gnss_antenna_y_m = v.gnss_antenna_y_m;
  so.ir_mounts = v.ir_mounts();
  so.ir_height_m = v.ir_z_m;
  if (nav.ir_guard_m > 0.0 && nav.ir_guard_m <= 0.12) {
    r.AddError("navigation.ir_guard_m",
               "must be 0 (off) or beyond the firmware's 0.12 m IR stop, or it guards nothing");
  }
  if (c.campaign.max_route_m < c.campaign.min_route_m) {
    r.AddError("sim.campaign.max_route_m", "must be >= sim.campaign.min_route_m");
  }

  safety::SupervisorOptions& sv = c.supervisor;
  sv.inputs = c.safety;
  if (!c.check_ekf) {
    sv.ekf_unhealthy.action = safety::Action::kNone;
    sv.ekf_no_heading.action = safety::Action::kNone;
  }
  if (const core::Status s = sv.Validate(); !s.ok()) r.AddError("safety", s.message());
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  if (!c.calibration_path.empty()) AUTOPILOT_RETURN_IF_ERROR(ApplyCalibration(&c));
  return c;
}

std::vector<ConfigKeyDoc> ConfigKeyDocs() {
  std::vector<ConfigKeyDoc> out;
  for (const KeyDecl& d : Declarations()) out.push_back(DocOf(d));
  return out;
}

std::string FormatConfigDoc(bool markdown) {
  const std::vector<ConfigKeyDoc> keys = ConfigKeyDocs();
  std::string out;
  if (markdown) {
    out +=
        "# Config keys\n\n"
        "Generated by `autopilot config --doc --markdown > docs/config.md` from the declarations\n"
        "in `src/config/app_config.cpp`; do not edit. Every key is optional: an absent key keeps "
        "the\n"
        "default; an unknown key, a wrong type or a value out of range stops start-up naming the\n"
        "file and the line. Paths are relative to the config file's folder.\n\n";
    out += "| key | unit | range | default | doc |\n|---|---|---|---|---|\n";
    for (const ConfigKeyDoc& k : keys) {
      out += "| `" + k.key + "` | " + k.unit + " | " + k.range + " | `" + k.default_value + "` | " +
             k.doc + " |\n";
    }
    return out;
  }
  std::size_t w[4] = {3, 4, 5, 7};  // "key", "unit", "range", "default"
  for (const ConfigKeyDoc& k : keys) {
    w[0] = std::max(w[0], k.key.size());
    w[1] = std::max(w[1], k.unit.size());
    w[2] = std::max(w[2], k.range.size());
    w[3] = std::max(w[3], k.default_value.size());
  }
  const auto row = [&](const std::string& a, const std::string& b, const std::string& c,
                       const std::string& d, const std::string& e) {
    std::string line;
    for (const auto& [cell, width] :
         {std::pair{&a, w[0]}, std::pair{&b, w[1]}, std::pair{&c, w[2]}, std::pair{&d, w[3]}}) {
      line += *cell + std::string(width - cell->size() + 2, ' ');
    }
    out += line + e + "\n";
  };
  row("key", "unit", "range", "default", "doc");
  for (const ConfigKeyDoc& k : keys) row(k.key, k.unit, k.range, k.default_value, k.doc);
  return out;
}

std::string FormatConfigValues(const AppConfig& config) {
  AppConfig c = config;
  std::string out;
  for (const KeyDecl& d : Declarations()) {
    if (std::holds_alternative<PerTask>(d.field)) {
      const auto member = std::get<PerTask>(d.field).member;
      const std::string leaf = std::string(d.key).substr(std::string("tasks.<task>.").size());
      for (const auto& [task, o] : c.tasks)
        out += "tasks." + task + "." + leaf + " = " + std::to_string(o.*member) + "\n";
    } else {
      out += std::string(d.key) + " = " + ValueOf(d, c) + "\n";
    }
  }
  return out;
}

}  // namespace autopilot::config
