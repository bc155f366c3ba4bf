#include "autopilot/estimation/icp_matcher.hpp"

#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/math/CMatrixFixed.h>
#include <mrpt/poses/CPose2D.h>
#include <mrpt/poses/CPosePDF.h>
#include <mrpt/poses/CPosePDFGaussian.h>
#include <mrpt/slam/CICP.h>

#include <cmath>
#include <exception>
#include <numbers>
#include <string>
#include <utility>

namespace autopilot::estimation {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Fills `map` with the finite points of `points`; returns how many went in.
int FillMap(const std::vector<Eigen::Vector2d>& points, mrpt::maps::CSimplePointsMap& map) {
  map.reserve(points.size());
  int count = 0;
  for (const Eigen::Vector2d& p : points) {
    if (!p.allFinite()) continue;
    map.insertPoint(static_cast<float>(p.x()), static_cast<float>(p.y()));
    ++count;
  }
  return count;
}

mrpt::slam::CICP::TConfigParams ToMrpt(const IcpMatcher::Options& o) {
  mrpt::slam::CICP::TConfigParams p;
  p.ICP_algorithm = o.method == IcpMatcher::Method::kClassic ? mrpt::slam::icpClassic
                                                             : mrpt::slam::icpLevenbergMarquardt;
  p.ICP_covariance_method = mrpt::slam::icpCovFiniteDifferences;
  p.maxIterations = static_cast<unsigned int>(o.max_iterations);
  p.thresholdDist = o.max_correspondence_distance_m;
  p.thresholdAng = 0.0;  // No range-proportional widening: the distance means what it says.
  p.smallestThresholdDist = o.min_correspondence_distance_m;
  p.ALFA = o.correspondence_distance_decay;
  p.minAbsStep_trans = o.min_step_m;
  p.minAbsStep_rot = o.min_step_rad;
  p.covariance_varPoints = o.point_stddev_m * o.point_stddev_m;
  p.corresponding_points_decimation = static_cast<uint32_t>(o.decimation);
  p.doRANSAC = false;  // Keeps the output a single Gaussian.
  p.skip_cov_calculation = false;
  p.skip_quality_calculation = true;
  return p;
}

IcpResult Invalid(std::string reason) {
  IcpResult r;
  r.valid = false;
  r.reason = std::move(reason);
  return r;
}

}  // namespace

double WrapAngle(double a_rad) {
  a_rad = std::remainder(a_rad, 2.0 * std::numbers::pi);
  return a_rad <= -std::numbers::pi ? a_rad + 2.0 * std::numbers::pi : a_rad;
}

Pose2d Compose(const Pose2d& a, const Pose2d& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m,
          WrapAngle(a.yaw_rad + b.yaw_rad)};
}

Pose2d Between(const Pose2d& a, const Pose2d& b) {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  const double dx = b.x_m - a.x_m, dy = b.y_m - a.y_m;
  return {c * dx + s * dy, -s * dx + c * dy, WrapAngle(b.yaw_rad - a.yaw_rad)};
}

core::Status IcpMatcher::Options::Validate() const {
  if (max_iterations < 1 || max_iterations > 1000) {
    return core::InvalidArgumentError("max_iterations must be in [1, 1000], got " +
                                      std::to_string(max_iterations));
  }
  if (!InRange(max_correspondence_distance_m, 1e-9, 10.0)) {
    return core::InvalidArgumentError("max_correspondence_distance_m must be in (0, 10], got " +
                                      std::to_string(max_correspondence_distance_m));
  }
  if (!InRange(min_correspondence_distance_m, 1e-9, max_correspondence_distance_m)) {
    return core::InvalidArgumentError(
        "min_correspondence_distance_m must be in (0, max_correspondence_distance_m], got " +
        std::to_string(min_correspondence_distance_m));
  }
  if (!InRange(correspondence_distance_decay, 1e-9, 1.0 - 1e-9)) {
    return core::InvalidArgumentError("correspondence_distance_decay must be in (0, 1), got " +
                                      std::to_string(correspondence_distance_decay));
  }
  if (!InRange(min_step_m, 1e-12, 0.1)) {
    return core::InvalidArgumentError("min_step_m must be in (0, 0.1], got " +
                                      std::to_string(min_step_m));
  }
  if (!InRange(min_step_rad, 1e-12, 0.1)) {
    return core::InvalidArgumentError("min_step_rad must be in (0, 0.1], got " +
                                      std::to_string(min_step_rad));
  }
  if (!InRange(point_stddev_m, 1e-9, 1.0)) {
    return core::InvalidArgumentError("point_stddev_m must be in (0, 1], got " +
                                      std::to_string(point_stddev_m));
  }
  if (decimation < 1 || decimation > 100) {
    return core::InvalidArgumentError("decimation must be in [1, 100], got " +
                                      std::to_string(decimation));
  }
  if (min_points < 3 || min_points > 100000) {
    return core::InvalidArgumentError("min_points must be in [3, 100000], got " +
                                      std::to_string(min_points));
  }
  if (!InRange(min_goodness, 0.0, 1.0)) {
    return core::InvalidArgumentError("min_goodness must be in [0, 1], got " +
                                      std::to_string(min_goodness));
  }
  return core::Status::Ok();
}

core::StatusOr<IcpMatcher> IcpMatcher::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return IcpMatcher(options);
}

IcpResult IcpMatcher::Match(const std::vector<Eigen::Vector2d>& reference,
                            const std::vector<Eigen::Vector2d>& current,
                            const Pose2d& initial_guess) const {
  if (!std::isfinite(initial_guess.x_m) || !std::isfinite(initial_guess.y_m) ||
      !std::isfinite(initial_guess.yaw_rad)) {
    return Invalid("initial guess is not finite");
  }
  mrpt::maps::CSimplePointsMap reference_map;
  mrpt::maps::CSimplePointsMap current_map;
  const int reference_count = FillMap(reference, reference_map);
  const int current_count = FillMap(current, current_map);
  if (reference_count < options_.min_points || current_count < options_.min_points) {
    return Invalid("too few points: reference " + std::to_string(reference_count) + ", current " +
                   std::to_string(current_count) + ", need " + std::to_string(options_.min_points));
  }

  mrpt::slam::CICP icp(ToMrpt(options_));
  mrpt::slam::CICP::TReturnInfo info;
  // The initial covariance is not used by the point-map methods; identity keeps it well formed.
  const mrpt::poses::CPosePDFGaussian guess(
      mrpt::poses::CPose2D(initial_guess.x_m, initial_guess.y_m, initial_guess.yaw_rad),
      mrpt::math::CMatrixDouble33::Identity());
  mrpt::poses::CPosePDF::Ptr pdf;
  try {
    // AlignPDF(m1, m2) estimates the pose of m2 relative to m1.
    pdf = icp.AlignPDF(&reference_map, &current_map, guess, info);
  } catch (const std::exception& e) {
    return Invalid(std::string("ICP failed: ") + e.what());
  }
  if (!pdf) return Invalid("ICP returned no estimate");

  const auto [cov, mean] = pdf->getCovarianceAndMean();
  IcpResult result;
  result.reference_from_current = {mean.x(), mean.y(), mean.phi()};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) result.covariance(r, c) = cov(r, c);
  }
  result.goodness = info.goodness;
  result.iterations = static_cast<int>(info.nIterations);

  if (!std::isfinite(mean.x()) || !std::isfinite(mean.y()) || !std::isfinite(mean.phi()) ||
      !result.covariance.allFinite()) {
    return Invalid("ICP estimate is not finite");
  }
  if (result.goodness < options_.min_goodness) {
    result.valid = false;
    result.reason = "goodness " + std::to_string(result.goodness) + " below " +
                    std::to_string(options_.min_goodness);
    return result;
  }
  result.valid = true;
  return result;
}

}  // namespace autopilot::estimation
