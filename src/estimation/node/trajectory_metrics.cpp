#include "autopilot/estimation/trajectory_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <limits>

#include "autopilot/config/channels.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/sim_truth_t.hpp"

namespace autopilot::estimation {

using namespace autopilot::config;
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double WrapPi(double a) { return std::remainder(a, 2.0 * M_PI); }

// The estimate at t by linear interpolation (yaw along the shorter arc), or nothing when t is
// outside its span, in a gap longer than max_gap, or next to an invalid sample.
struct Lookup {
  bool found = false;
  bool valid = false;
  PoseSample pose;
};
Lookup At(const std::vector<PoseSample>& track, core::TimeUs t_us, core::TimeUs max_gap_us) {
  Lookup out;
  auto hi = std::lower_bound(track.begin(), track.end(), t_us,
                             [](const PoseSample& p, core::TimeUs t) { return p.t_us < t; });
  if (hi == track.end()) return out;
  if (hi->t_us == t_us) {
    out.found = true;
    out.valid = hi->valid;
    out.pose = *hi;
    return out;
  }
  if (hi == track.begin()) return out;
  const auto lo = hi - 1;
  if (hi->t_us - lo->t_us > max_gap_us) return out;
  out.found = true;
  out.valid = lo->valid && hi->valid;
  const double a = static_cast<double>(t_us - lo->t_us) / static_cast<double>(hi->t_us - lo->t_us);
  out.pose.t_us = t_us;
  out.pose.x_m = lo->x_m + a * (hi->x_m - lo->x_m);
  out.pose.y_m = lo->y_m + a * (hi->y_m - lo->y_m);
  out.pose.yaw_rad = WrapPi(lo->yaw_rad + a * WrapPi(hi->yaw_rad - lo->yaw_rad));
  return out;
}

bool InWindow(core::TimeUs t_us, const TrajectoryMetricsOptions& o) {
  const double t = core::ToSeconds(t_us);
  return t >= o.from_s && t <= o.to_s;
}

}  // namespace

ErrorStats Summarize(std::vector<double> errors) {
  ErrorStats s;
  s.count = static_cast<std::int64_t>(errors.size());
  if (errors.empty()) {
    s.rmse = s.mean = s.p50 = s.p95 = s.max = kNaN;
    return s;
  }
  double sum = 0.0;
  double sum_sq = 0.0;
  for (const double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  std::sort(errors.begin(), errors.end());
  const auto rank = [&](double q) {
    return errors[static_cast<std::size_t>(std::min(n - 1.0, std::floor(q * (n - 1.0) + 0.5)))];
  };
  s.p50 = rank(0.50);
  s.p95 = rank(0.95);
  s.max = errors.back();
  return s;
}

TrajectoryMetrics CompareTrajectories(const std::vector<PoseSample>& estimate,
                                      const std::vector<PoseSample>& truth,
                                      const TrajectoryMetricsOptions& options) {
  TrajectoryMetrics m;
  const core::TimeUs max_gap_us = core::FromSeconds(options.max_gap_s);
  const core::TimeUs delta_us = core::FromSeconds(options.rpe_delta_s);
  std::vector<double> ate;
  std::vector<double> ate_yaw;
  std::vector<double> rpe_t;
  std::vector<double> rpe_r;
  for (const PoseSample& g : truth) {
    if (!InWindow(g.t_us, options)) continue;
    ++m.truth_samples;
    const Lookup e = At(estimate, g.t_us, max_gap_us);
    if (!e.found) continue;
    if (!e.valid) {
      ++m.invalid_estimates;
      continue;
    }
    ate.push_back(std::hypot(e.pose.x_m - g.x_m, e.pose.y_m - g.y_m));
    ate_yaw.push_back(std::abs(WrapPi(e.pose.yaw_rad - g.yaw_rad)));

    // RPE: the motion from this truth sample to the one delta later, in the start's frame.
    const Lookup g1 = At(truth, g.t_us + delta_us, max_gap_us);
    const Lookup e1 = At(estimate, g.t_us + delta_us, max_gap_us);
    if (!g1.found || !e1.found || !e1.valid || !InWindow(g.t_us + delta_us, options)) continue;
    const auto rel = [](const PoseSample& a, const PoseSample& b, double* dx, double* dy) {
      const double c = std::cos(a.yaw_rad);
      const double s = std::sin(a.yaw_rad);
      const double ex = b.x_m - a.x_m;
      const double ey = b.y_m - a.y_m;
      *dx = c * ex + s * ey;
      *dy = -s * ex + c * ey;
    };
    double gdx = 0, gdy = 0, edx = 0, edy = 0;
    rel(g, g1.pose, &gdx, &gdy);
    rel(e.pose, e1.pose, &edx, &edy);
    rpe_t.push_back(std::hypot(edx - gdx, edy - gdy));
    const double gdyaw = WrapPi(g1.pose.yaw_rad - g.yaw_rad);
    const double edyaw = WrapPi(e1.pose.yaw_rad - e.pose.yaw_rad);
    rpe_r.push_back(std::abs(WrapPi(edyaw - gdyaw)));
  }
  m.ate_m = Summarize(std::move(ate));
  m.ate_yaw_rad = Summarize(std::move(ate_yaw));
  m.rpe_trans_m = Summarize(std::move(rpe_t));
  m.rpe_yaw_rad = Summarize(std::move(rpe_r));
  return m;
}

ErrorStats CompareFixes(const std::vector<PoseSample>& fixes, const std::vector<PoseSample>& truth,
                        const TrajectoryMetricsOptions& options) {
  std::vector<double> errors;
  const core::TimeUs max_gap_us = core::FromSeconds(options.max_gap_s);
  for (const PoseSample& f : fixes) {
    if (!f.valid || !InWindow(f.t_us, options)) continue;
    const Lookup g = At(truth, f.t_us, max_gap_us);
    if (!g.found) continue;
    errors.push_back(std::hypot(f.x_m - g.pose.x_m, f.y_m - g.pose.y_m));
  }
  return Summarize(std::move(errors));
}

core::StatusOr<LoggedTrajectories> ReadLoggedTrajectories(const std::string& log_path) {
  lcm::LogFile log(log_path, "r");
  if (!log.good()) return core::NotFoundError("cannot open LCM log " + log_path);
  LoggedTrajectories out;
  std::int64_t undecodable = 0;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    if (e->channel == kPoseEstimate) {
      autopilot::pose_estimate_t m;
      if (m.decode(e->data, 0, e->datalen) < 0) {
        ++undecodable;
        continue;
      }
      out.estimate.push_back(
          {m.header.sample_time_us, m.x_m, m.y_m, m.yaw_rad, static_cast<bool>(m.converged)});
    } else if (e->channel == kSimTruth) {
      autopilot::sim_truth_t m;
      if (m.decode(e->data, 0, e->datalen) < 0) {
        ++undecodable;
        continue;
      }
      out.truth.push_back({m.header.sample_time_us, m.x_m, m.y_m, m.yaw_rad, true});
    } else if (e->channel == kGnssFix) {
      autopilot::gnss_fix_t m;
      if (m.decode(e->data, 0, e->datalen) < 0) {
        ++undecodable;
        continue;
      }
      out.fixes.push_back(
          {m.header.sample_time_us, m.east_m, m.north_m, 0.0, static_cast<bool>(m.has_fix)});
    }
  }
  if (undecodable > 0) {
    return core::InvalidArgumentError(log_path + ": " + std::to_string(undecodable) +
                                      " undecodable estimate/truth/fix events");
  }
  const auto by_time = [](const PoseSample& a, const PoseSample& b) { return a.t_us < b.t_us; };
  for (auto* v : {&out.estimate, &out.truth, &out.fixes})
    std::stable_sort(v->begin(), v->end(), by_time);
  return out;
}

}  // namespace autopilot::estimation
