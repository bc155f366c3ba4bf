// Relative poses (ICP lidar odometry, visual odometry) and their covariance matching: each
// source's window of reported-covariance NIS and whitened innovations scales what it reports.

#include <algorithm>
#include <cmath>

#include "robot_ekf_internal.hpp"

namespace autopilot::estimation {
namespace ekf_internal {

double FilterState::NisWindow::Mean() const {
  double sum = 0.0;
  for (int i = 0; i < count; ++i) sum += nis[static_cast<std::size_t>(i)];
  return count > 0 ? sum / count : 0.0;
}

double FilterState::NisWindow::BiasStatistic() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) sum += white[static_cast<std::size_t>(i)];
  return count > 0 ? sum.squaredNorm() / count : 0.0;
}

void FilterState::NisWindow::Push(double v, const Eigen::Vector3d& w, int window) {
  nis[static_cast<std::size_t>(next)] = v;
  white[static_cast<std::size_t>(next)] = w;
  next = (next + 1) % window;
  count = std::min(count + 1, window);
}

}  // namespace ekf_internal

using namespace ekf_internal;

Outcome RobotEkf::Impl::ApplyRelative(FilterState& s, const RelativeInput& rel) {
  const RelativePoseSample& r = rel.sample;
  Update u;
  u.model = Model::kRelative;
  u.dim = 3;
  u.z << r.dx_m, r.dy_m, r.dyaw_rad;
  u.interval_s = ToSeconds(r.t1_us - r.t0_us);
  u.gate = gate[3];
  u.r = r.covariance;
  // The covariance scaled by the source's recent consistency.
  const int window = options.relative_nis_window;
  FilterState::NisWindow& w = s.relative_nis[rel.source == EkfSource::kVisualOdometry ? 1 : 0];
  if (window > 0 && w.count == window) {
    // A persistent bias scales by the statistic itself (its mean innovation then sits
    // within a sigma of the window's): the statistic past its chi-square 99.9 % point
    // once divided by the scatter the mean NIS shows (the X4's honest ICP runs ~1.4x its
    // reported variance, which alone would pass the point one window in a hundred).
    constexpr double kBiasChi2 = 16.27;  // 3 degrees of freedom, 99.9 %
    const double mean = w.Mean();
    const double bias = w.BiasStatistic();
    const bool biased = bias > kBiasChi2 * std::max(1.0, mean / 3.0);
    const double scale = std::clamp(std::max(mean, biased ? bias : 0.0) / 3.0, 1.0,
                                    options.relative_max_noise_scale);
    if (scale > 1.0) {
      u.scaled = true;
      u.r_reported = r.covariance;
      u.r = scale * r.covariance;
    }
  }
  const Outcome o = Correct(s, u, rel.source);
  if (window > 0 && std::isfinite(u.nis_reported)) w.Push(u.nis_reported, u.white_reported, window);
  return o;
}

}  // namespace autopilot::estimation
