#include "autopilot/estimation/carmen_eval.hpp"

#include "autopilot/estimation/lidar_slam.hpp"
#include "autopilot/mapping/occupancy_grid.hpp"
#include "autopilot/estimation/scan_to_map.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <numeric>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace autopilot::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Reads one line of at most `max_chars` characters into `line`. Returns false at end of input;
// sets `too_long` (and discards the rest of the line) when the line is longer.
bool ReadBoundedLine(std::istream& in, std::int64_t max_chars, std::string& line, bool& too_long) {
  line.clear();
  too_long = false;
  std::streambuf* buf = in.rdbuf();
  if (buf == nullptr) return false;
  bool any = false;
  for (;;) {
    const int c = buf->sbumpc();
    if (c == std::char_traits<char>::eof()) return any;
    any = true;
    if (c == '\n') return true;
    if (too_long) continue;
    if (static_cast<std::int64_t>(line.size()) >= max_chars) {
      too_long = true;
      line.clear();
      continue;
    }
    line.push_back(static_cast<char>(c));
  }
}

// Splits on blanks without copying.
void Tokenize(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

// Parses a whole token as a finite double.
bool ParseDouble(std::string_view token, double& value) {
  if (token.empty() || token.size() > 64) return false;
  char buf[65];
  token.copy(buf, token.size());
  buf[token.size()] = '\0';
  char* end = nullptr;
  value = std::strtod(buf, &end);
  return end == buf + token.size() && std::isfinite(value);
}

bool ParseInt(std::string_view token, int max_value, int& value) {
  double d = 0.0;
  if (!ParseDouble(token, d) || d < 0.0 || d > max_value || d != std::floor(d)) return false;
  value = static_cast<int>(d);
  return true;
}

// FLASER n r1..rn x y theta odom_x odom_y odom_theta ipc_timestamp ipc_hostname logger_timestamp
bool ParseFlaser(const std::vector<std::string_view>& t, int max_readings, CarmenScan& scan) {
  int n = 0;
  if (t.size() < 2 || !ParseInt(t[1], max_readings, n)) return false;
  const std::size_t count = static_cast<std::size_t>(n);
  if (t.size() != 2 + count + 9) return false;
  scan.ranges_m.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    if (!ParseDouble(t[2 + i], scan.ranges_m[i])) return false;
  }
  const std::size_t p = 2 + count;
  return ParseDouble(t[p], scan.laser_pose.x_m) && ParseDouble(t[p + 1], scan.laser_pose.y_m) &&
         ParseDouble(t[p + 2], scan.laser_pose.yaw_rad) &&
         ParseDouble(t[p + 3], scan.odom_pose.x_m) && ParseDouble(t[p + 4], scan.odom_pose.y_m) &&
         ParseDouble(t[p + 5], scan.odom_pose.yaw_rad) && ParseDouble(t[p + 6], scan.ipc_time_s) &&
         ParseDouble(t[p + 8], scan.logger_time_s);
}

// ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp
bool ParseOdom(const std::vector<std::string_view>& t, CarmenOdom& odom) {
  double unused = 0.0;
  return t.size() == 10 && ParseDouble(t[1], odom.pose.x_m) && ParseDouble(t[2], odom.pose.y_m) &&
         ParseDouble(t[3], odom.pose.yaw_rad) && ParseDouble(t[4], unused) &&
         ParseDouble(t[5], unused) && ParseDouble(t[6], unused) &&
         ParseDouble(t[7], odom.ipc_time_s) && ParseDouble(t[9], unused);
}

struct Stats {
  double mean = 0.0;
  double std = 0.0;
};

Stats MeanStd(const std::vector<double>& v) {
  Stats s;
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  if (v.size() < 2) return s;
  double sq = 0.0;
  for (double x : v) sq += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(sq / static_cast<double>(v.size() - 1));
  return s;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double idx = q * static_cast<double>(v.size() - 1);
  return v[static_cast<std::size_t>(std::lround(idx))];
}

// Adds points every `spacing_m` between consecutive points closer than `max_gap_m`; the count
// is bounded by (max_gap_m / spacing_m + 1) per input point.
std::vector<Eigen::Vector2d> Resample(const std::vector<Eigen::Vector2d>& points, double spacing_m,
                                      double max_gap_m) {
  if (spacing_m <= 0.0 || points.size() < 2) return points;
  std::vector<Eigen::Vector2d> out;
  out.reserve(points.size() * 4);
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    out.push_back(points[i]);
    const Eigen::Vector2d d = points[i + 1] - points[i];
    const double gap_m = d.norm();
    if (gap_m >= max_gap_m || gap_m <= spacing_m) continue;
    const int steps = static_cast<int>(gap_m / spacing_m);
    for (int k = 1; k < steps; ++k) {
      out.push_back(points[i] + d * (static_cast<double>(k) / static_cast<double>(steps)));
    }
  }
  out.push_back(points.back());
  return out;
}

// Lidar odometry or SLAM over a whole log with its odometry as the prior: every scan's pose.
struct LogRun {
  std::vector<Pose2d> poses;
  int fallbacks = 0;       // Scans the odometry kept the prediction for.
  LidarSlam::Stats stats;  // SLAM only.
  double seconds = 0.0;
};

// Feeds each scan with its odometry increment to `add(points, t_s, prediction, start)`, which
// returns the scan's pose; times each call into `step_ms` and keeps the points in `scans_out`.
template <typename Add>
double FeedLog(const CarmenLog& log, const ScanGeometry& geometry, Add&& add,
               std::vector<std::vector<Eigen::Vector2d>>* scans_out, std::vector<double>* step_ms,
               std::vector<Pose2d>& poses) {
  const auto start = std::chrono::steady_clock::now();
  Pose2d last_odom = log.scans.front().odom_pose;
  for (const CarmenScan& scan : log.scans) {
    std::vector<Eigen::Vector2d> points = ScanToPoints(scan, geometry);
    const Pose2d prediction = Between(last_odom, scan.odom_pose);
    last_odom = scan.odom_pose;
    // Wall time per scan is a figure of the tools, not an input of the core.
    const auto t0 = std::chrono::steady_clock::now();
    poses.push_back(add(points, scan.ipc_time_s, prediction, log.scans.front().odom_pose));
    if (step_ms != nullptr) {
      step_ms->push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
              .count());
    }
    if (scans_out != nullptr) scans_out->push_back(std::move(points));
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

core::StatusOr<LogRun> RunOdometry(const CarmenLog& log, const ScanGeometry& geometry,
                                   std::vector<std::vector<Eigen::Vector2d>>* scans_out,
                                   std::vector<double>* step_ms) {
  ScanToMapOdometry::Options o;
  // The map holds what the laser can see from where it is (KISS-ICP's local map radius).
  o.map_radius_m = geometry.max_range_m;
  auto odometry = ScanToMapOdometry::Create(o);
  if (!odometry.ok()) return odometry.status();
  LogRun run;
  run.seconds = FeedLog(
      log, geometry,
      [&](const std::vector<Eigen::Vector2d>& p, double t, const Pose2d& pred, const Pose2d& s) {
        const ScanToMapOdometry::Result r = (*odometry)->Add(p, t, pred, s);
        if (!r.valid) ++run.fallbacks;
        return r.pose;
      },
      scans_out, step_ms, run.poses);
  return run;
}

core::StatusOr<LogRun> RunSlam(const CarmenLog& log, const ScanGeometry& geometry,
                               std::vector<std::vector<Eigen::Vector2d>>* scans_out,
                               std::vector<double>* step_ms) {
  LidarSlam::Options o;
  o.odometry.map_radius_m = geometry.max_range_m;
  auto slam = LidarSlam::Create(o);
  if (!slam.ok()) return slam.status();
  LogRun run;
  std::vector<Pose2d> online;
  run.seconds = FeedLog(
      log, geometry,
      [&](const std::vector<Eigen::Vector2d>& p, double t, const Pose2d& pred, const Pose2d& s) {
        return (*slam)->Add(p, t, pred, s);
      },
      scans_out, step_ms, online);
  const auto t0 = std::chrono::steady_clock::now();
  run.poses = (*slam)->Finish();
  run.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  run.stats = (*slam)->stats();
  return run;
}

// Opens and reads a CARMEN log; false with the message on `out` when it cannot be used.
bool ReadCarmen(const std::string& clf, const CarmenParseOptions& parse, std::ostream& out,
                CarmenLog& log) {
  std::ifstream in(clf);
  if (!in) {
    out << "error: cannot open CARMEN log " << clf << "\n";
    return false;
  }
  log = ParseCarmenLog(in, parse);
  return true;
}

}  // namespace

core::Status CarmenParseOptions::Validate() const {
  if (max_readings < 1 || max_readings > 100000) {
    return core::InvalidArgumentError("max_readings must be in [1, 100000]");
  }
  if (max_line_chars < 64 || max_line_chars > 100000000) {
    return core::InvalidArgumentError("max_line_chars must be in [64, 1e8]");
  }
  if (max_scans < 0) return core::InvalidArgumentError("max_scans must be >= 0");
  return core::Status::Ok();
}

CarmenLog ParseCarmenLog(std::istream& in, const CarmenParseOptions& options) {
  CarmenLog log;
  std::string line;
  std::vector<std::string_view> tokens;
  bool too_long = false;
  while (ReadBoundedLine(in, options.max_line_chars, line, too_long)) {
    if (too_long) {
      ++log.malformed_lines;
      continue;
    }
    Tokenize(line, tokens);
    if (tokens.empty() || tokens[0].front() == '#') {
      ++log.ignored_lines;
    } else if (tokens[0] == "FLASER") {
      CarmenScan scan;
      if (ParseFlaser(tokens, options.max_readings, scan)) {
        log.scans.push_back(std::move(scan));
        if (options.max_scans > 0 && static_cast<int>(log.scans.size()) >= options.max_scans) break;
      } else {
        ++log.malformed_lines;
      }
    } else if (tokens[0] == "ODOM") {
      CarmenOdom odom;
      if (ParseOdom(tokens, odom)) {
        log.odom.push_back(odom);
      } else {
        ++log.malformed_lines;
      }
    } else {
      ++log.ignored_lines;
    }
  }
  return log;
}

RelationSet ParseRelations(std::istream& in) {
  RelationSet set;
  std::string line;
  std::vector<std::string_view> tokens;
  bool too_long = false;
  while (ReadBoundedLine(in, 4096, line, too_long)) {
    if (too_long) {
      ++set.malformed_lines;
      continue;
    }
    Tokenize(line, tokens);
    if (tokens.empty() || tokens[0].front() == '#') continue;
    double v[8] = {};
    bool ok = tokens.size() == 8;
    for (std::size_t i = 0; ok && i < 8; ++i) ok = ParseDouble(tokens[i], v[i]);
    if (!ok) {
      ++set.malformed_lines;
      continue;
    }
    set.relations.push_back({v[0], v[1], {v[2], v[3], v[7]}});
  }
  return set;
}

core::Status ScanGeometry::Validate() const {
  if (!(fov_rad > 0.0 && fov_rad <= 2.0 * kPi)) {
    return core::InvalidArgumentError("fov_rad must be in (0, 2 pi]");
  }
  if (!(min_range_m >= 0.0 && min_range_m < max_range_m)) {
    return core::InvalidArgumentError("min_range_m must be in [0, max_range_m)");
  }
  if (!(max_range_m <= 1000.0)) return core::InvalidArgumentError("max_range_m must be <= 1000");
  return core::Status::Ok();
}

std::vector<Eigen::Vector2d> ScanToPoints(const CarmenScan& scan, const ScanGeometry& geometry) {
  std::vector<Eigen::Vector2d> points;
  const std::size_t n = scan.ranges_m.size();
  if (n == 0) return points;
  points.reserve(n);
  // An odd count spans the field of view end to end (361 beams at 0.5 deg over 180 deg); an even
  // count is the field of view at fov / n a beam, the last one short of the left edge (the
  // Freiburg logs' 180 beams at 1 deg, -90 to +89 deg).
  const double intervals = static_cast<double>(n % 2 == 1 ? n - 1 : n);
  const double step_rad = n > 1 ? geometry.fov_rad / intervals : 0.0;
  const double start_rad = n > 1 ? -0.5 * geometry.fov_rad : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = scan.ranges_m[i];
    if (!std::isfinite(r) || r < geometry.min_range_m || r >= geometry.max_range_m) continue;
    const double a = start_rad + step_rad * static_cast<double>(i);
    points.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  return points;
}

core::Status IcpOdometry::Options::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(icp.Validate());
  AUTOPILOT_RETURN_IF_ERROR(geometry.Validate());
  if (!(key_distance_m >= 0.0 && key_distance_m <= 100.0)) {
    return core::InvalidArgumentError("key_distance_m must be in [0, 100]");
  }
  if (!(key_angle_rad >= 0.0 && key_angle_rad <= kPi)) {
    return core::InvalidArgumentError("key_angle_rad must be in [0, pi]");
  }
  if (!(key_resample_spacing_m >= 0.0 && key_resample_spacing_m <= 1.0)) {
    return core::InvalidArgumentError("key_resample_spacing_m must be in [0, 1]");
  }
  if (!(key_max_gap_m > 0.0 && key_max_gap_m <= 10.0)) {
    return core::InvalidArgumentError("key_max_gap_m must be in (0, 10]");
  }
  return core::Status::Ok();
}

core::StatusOr<IcpOdometry> IcpOdometry::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  core::StatusOr<IcpMatcher> matcher = IcpMatcher::Create(options.icp);
  if (!matcher.ok()) return matcher.status();
  return IcpOdometry(options, std::move(matcher).value());
}

IcpOdometry::Step IcpOdometry::Add(const CarmenScan& scan) {
  Step step;
  std::vector<Eigen::Vector2d> points = ScanToPoints(scan, options_.geometry);
  if (scans_ == 0) {
    ++scans_;
    step.pose = scan.odom_pose;
    step.icp_valid = true;
    key_points_ = Resample(points, options_.key_resample_spacing_m, options_.key_max_gap_m);
    key_pose_ = last_pose_ = scan.odom_pose;
    last_odom_pose_ = scan.odom_pose;
    return step;
  }
  ++scans_;
  // Prediction: the previous estimate moved by the odometry increment.
  const Pose2d predicted = Compose(last_pose_, Between(last_odom_pose_, scan.odom_pose));
  last_odom_pose_ = scan.odom_pose;
  const IcpResult match = matcher_.Match(key_points_, points, Between(key_pose_, predicted));
  if (match.valid) {
    step.pose = Compose(key_pose_, match.reference_from_current);
    step.icp_valid = true;
  } else {
    step.pose = predicted;
    step.reason = match.reason;
    ++fallbacks_;
  }
  last_pose_ = step.pose;
  const Pose2d from_key = Between(key_pose_, step.pose);
  const bool every_scan = options_.key_distance_m <= 0.0 && options_.key_angle_rad <= 0.0;
  // A scan too sparse to match keeps the old key, so the next scan is matched across the gap;
  // any other failed match retires the key, whose view no longer agrees with the scan.
  const bool usable = static_cast<int>(points.size()) >= options_.icp.min_points;
  if (usable && (every_scan || !match.valid ||
                 std::hypot(from_key.x_m, from_key.y_m) >= options_.key_distance_m ||
                 std::abs(from_key.yaw_rad) >= options_.key_angle_rad)) {
    key_points_ = Resample(points, options_.key_resample_spacing_m, options_.key_max_gap_m);
    key_pose_ = step.pose;
  }
  return step;
}

RelationError ComputeRelationError(const std::vector<double>& times_s,
                                   const std::vector<Pose2d>& poses,
                                   const std::vector<Relation>& relations, double tolerance_s) {
  RelationError result;
  const std::size_t n = std::min(times_s.size(), poses.size());
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(),
            [&times_s](std::size_t a, std::size_t b) { return times_s[a] < times_s[b]; });
  // Index of the pose whose time is closest to t, or n when none is within the tolerance.
  auto closest = [&](double t) -> std::size_t {
    auto it = std::lower_bound(order.begin(), order.end(), t,
                               [&times_s](std::size_t i, double v) { return times_s[i] < v; });
    std::size_t best = n;
    double best_dt = tolerance_s;
    if (it != order.end() && std::abs(times_s[*it] - t) <= best_dt) {
      best = *it;
      best_dt = std::abs(times_s[*it] - t);
    }
    if (it != order.begin() && std::abs(times_s[*(it - 1)] - t) <= best_dt) best = *(it - 1);
    return best;
  };
  std::vector<double> trans_m;
  std::vector<double> rot_deg;
  for (const Relation& rel : relations) {
    const std::size_t i1 = closest(rel.t1_s);
    const std::size_t i2 = closest(rel.t2_s);
    if (i1 == n || i2 == n) {
      ++result.unmatched;
      continue;
    }
    const Pose2d est = Between(poses[i1], poses[i2]);
    const Pose2d err = Between(rel.pose, est);  // rel^-1 * est.
    trans_m.push_back(std::hypot(err.x_m, err.y_m));
    rot_deg.push_back(std::abs(WrapAngle(err.yaw_rad)) * 180.0 / kPi);
  }
  result.used = static_cast<int>(trans_m.size());
  const Stats t = MeanStd(trans_m);
  const Stats r = MeanStd(rot_deg);
  result.trans_mean_m = t.mean;
  result.trans_std_m = t.std;
  result.rot_mean_deg = r.mean;
  result.rot_std_deg = r.std;
  return result;
}

int EvalIcpCarmen(const std::string& clf, const std::string& relations, std::ostream& out,
                  const EvalIcpOptions& options) {
  if (options.mode != "odometry" && options.mode != "slam" && options.mode != "scan-to-scan") {
    out << "error: unknown mode '" << options.mode << "' (odometry, slam, scan-to-scan)\n";
    return 1;
  }
  std::ifstream rel_in(relations);
  if (!rel_in) {
    out << "error: cannot open relations file " << relations << "\n";
    return 1;
  }
  CarmenParseOptions parse_options;
  parse_options.max_scans = std::max(0, options.max_scans);
  CarmenLog log;
  if (!ReadCarmen(clf, parse_options, out, log)) return 1;
  const RelationSet rel = ParseRelations(rel_in);
  out << "log: " << log.scans.size() << " scans, " << log.odom.size() << " odom, "
      << log.malformed_lines << " malformed lines\n";
  out << "relations: " << rel.relations.size() << " read, " << rel.malformed_lines
      << " malformed lines\n";
  if (log.scans.empty()) {
    out << "error: no FLASER scans in " << clf << "\n";
    return 1;
  }

  std::vector<double> times_s;
  std::vector<Pose2d> icp_poses;
  std::vector<Pose2d> odom_poses;
  std::vector<double> step_ms;
  int fallbacks = 0;
  int scans = 0;
  // Wall time per scan is a figure of this tool, not an input of the core.
  auto timed = [&step_ms](auto&& step) {
    const auto start = std::chrono::steady_clock::now();
    auto pose = step();
    const auto stop = std::chrono::steady_clock::now();
    step_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
    return pose;
  };
  if (options.mode == "scan-to-scan") {
    core::StatusOr<IcpOdometry> odometry = IcpOdometry::Create(IcpOdometry::Options{});
    if (!odometry.ok()) {
      out << "error: " << odometry.status().ToString() << "\n";
      return 1;
    }
    for (const CarmenScan& scan : log.scans) {
      icp_poses.push_back(timed([&] { return odometry->Add(scan).pose; }));
    }
    fallbacks = odometry->fallbacks();
    scans = odometry->scans();
  } else if (options.mode == "slam") {
    auto run = RunSlam(log, ScanGeometry{}, nullptr, &step_ms);
    if (!run.ok()) {
      out << "error: " << run.status().ToString() << "\n";
      return 1;
    }
    icp_poses = run->poses;
    char line[256];
    std::snprintf(line, sizeof line,
                  "slam: %d keyframes, %d loop closures of %d tried, %d optimisations, %.2f s "
                  "for the whole log\n",
                  run->stats.keyframes, run->stats.loop_closures, run->stats.loop_candidates,
                  run->stats.optimisations, run->seconds);
    out << line;
    scans = run->stats.scans;
  } else {
    auto run = RunOdometry(log, ScanGeometry{}, nullptr, &step_ms);
    if (!run.ok()) {
      out << "error: " << run.status().ToString() << "\n";
      return 1;
    }
    icp_poses = run->poses;
    fallbacks = run->fallbacks;
    scans = static_cast<int>(run->poses.size());
  }
  for (const CarmenScan& scan : log.scans) {
    times_s.push_back(scan.ipc_time_s);
    odom_poses.push_back(scan.odom_pose);  // Raw odometry; x y theta may be corrected poses.
  }
  if (!options.trajectory_out.empty()) {
    std::ofstream traj(options.trajectory_out);
    char line[160];
    for (std::size_t i = 0; i < icp_poses.size() && traj; ++i) {
      std::snprintf(line, sizeof line, "%.5f %.6f %.6f %.7f\n", times_s[i], icp_poses[i].x_m,
                    icp_poses[i].y_m, icp_poses[i].yaw_rad);
      traj << line;
    }
    if (!traj) {
      out << "error: cannot write trajectory " << options.trajectory_out << "\n";
      return 1;
    }
  }
  const RelationError icp = ComputeRelationError(times_s, icp_poses, rel.relations);
  const RelationError odo = ComputeRelationError(times_s, odom_poses, rel.relations);
  out << "icp (" << options.mode << "): " << scans << " scans, " << fallbacks
      << " fell back to odometry\n";
  char buf[512];
  std::snprintf(buf, sizeof buf, "icp time per scan: p50=%.3f ms p99=%.3f ms max=%.3f ms\n",
                Percentile(step_ms, 0.5), Percentile(step_ms, 0.99),
                *std::max_element(step_ms.begin(), step_ms.end()));
  out << buf;
  out << "relations used: " << icp.used << ", unmatched: " << icp.unmatched << "\n";
  if (icp.used == 0) {
    out << "error: no relation matched the scans' timestamps\n";
    return 1;
  }
  std::snprintf(buf, sizeof buf,
                "icp:  trans %.4f +- %.4f m  rot %.4f +- %.4f deg\n"
                "odom: trans %.4f +- %.4f m  rot %.4f +- %.4f deg\n",
                icp.trans_mean_m, icp.trans_std_m, icp.rot_mean_deg, icp.rot_std_deg,
                odo.trans_mean_m, odo.trans_std_m, odo.rot_mean_deg, odo.rot_std_deg);
  out << buf;
  std::snprintf(buf, sizeof buf,
                "icp_trans_m=%.4f icp_rot_deg=%.4f odom_trans_m=%.4f odom_rot_deg=%.4f\n",
                icp.trans_mean_m, icp.rot_mean_deg, odo.trans_mean_m, odo.rot_mean_deg);
  out << buf;
  return 0;
}

int BuildCarmenMap(const std::string& clf, const std::string& out_dir, std::ostream& out,
                   const CarmenMapOptions& options) {
  if (options.mode != "slam" && options.mode != "odometry") {
    out << "error: unknown mode '" << options.mode << "' (slam, odometry)\n";
    return 1;
  }
  CarmenLog log;
  if (!ReadCarmen(clf, {}, out, log)) return 1;
  out << "log: " << log.scans.size() << " scans, " << log.malformed_lines << " malformed lines\n";
  if (log.scans.empty()) {
    out << "error: no FLASER scans in " << clf << "\n";
    return 1;
  }
  const ScanGeometry geometry;
  std::vector<std::vector<Eigen::Vector2d>> scans;
  auto run = options.mode == "slam" ? RunSlam(log, geometry, &scans, nullptr)
                                     : RunOdometry(log, geometry, &scans, nullptr);
  if (!run.ok()) {
    out << "error: " << run.status().ToString() << "\n";
    return 1;
  }
  const std::vector<Pose2d>& poses = run->poses;
  const LidarSlam::Stats& st = run->stats;
  std::vector<Eigen::Vector3d> grid_poses;
  std::vector<double> times_s;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    grid_poses.emplace_back(poses[i].x_m, poses[i].y_m, poses[i].yaw_rad);
    times_s.push_back(log.scans[i].ipc_time_s);
  }
  mapping::OccupancyGrid::Options go;
  go.resolution_m = options.resolution_m;
  go.max_range_m = geometry.max_range_m;
  auto grid = mapping::WriteMapFolder(out_dir, times_s, grid_poses, scans, go);
  if (!grid.ok()) {
    out << "error: " << grid.status().ToString() << "\n";
    return 1;
  }
  char line[256];
  const double whole_s = run->seconds;
  std::snprintf(line, sizeof line,
                "map (%s): %d keyframes, %d loop closures, %dx%d cells of %.3f m, %zu occupied, "
                "%.2f s\n",
                options.mode.c_str(), st.keyframes, st.loop_closures, grid->width(),
                grid->height(), grid->resolution_m(), grid->OccupiedCentres().size(), whole_s);
  out << line;
  out << "wrote " << out_dir << "/map.pgm, map.yaml, trajectory.txt\n";
  return 0;
}

}  // namespace autopilot::estimation
