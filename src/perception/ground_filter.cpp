#include "autopilot/perception/ground_filter.hpp"

#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <utility>

namespace autopilot::perception {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Eigen::Vector3f ToEigen(const pcl::PointXYZ& p) { return {p.x, p.y, p.z}; }

// Std dev of the inliers along their second principal axis: ~0 for points on a line.
float InPlaneMinorSpread(const Cloud& cloud, const std::vector<int>& inliers) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : inliers) mean += ToEigen(cloud[static_cast<std::size_t>(i)]).cast<double>();
  mean /= static_cast<double>(inliers.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : inliers) {
    const Eigen::Vector3d d = ToEigen(cloud[static_cast<std::size_t>(i)]).cast<double>() - mean;
    cov += d * d.transpose();
  }
  cov /= static_cast<double>(inliers.size());
  // Ascending eigenvalues: normal direction, minor in-plane axis, major in-plane axis.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov, Eigen::EigenvaluesOnly);
  return static_cast<float>(std::sqrt(std::max(0.0, solver.eigenvalues()(1))));
}

}  // namespace

core::Status GroundFilter::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("perception::GroundFilter::Options: " + what);
  };
  if (!(voxel_leaf_size_m >= 0.01F && voxel_leaf_size_m <= 1.0F)) {
    return bad("voxel_leaf_size_m must be in [0.01, 1]");
  }
  if (!(max_range_m > 0.0F && max_range_m <= 100.0F)) return bad("max_range_m must be in (0, 100]");
  // PCL's VoxelGrid refuses (and prints) when the grid has more voxels than an int32 indexes.
  const double cells_per_axis = 2.0 * max_range_m / voxel_leaf_size_m + 1.0;
  if (cells_per_axis * cells_per_axis * cells_per_axis >= static_cast<double>(INT32_MAX)) {
    return bad(
        "(2 max_range_m / voxel_leaf_size_m)^3 must be < 2^31: raise the leaf or lower "
        "the range");
  }
  if (!(distance_threshold_m > 0.0F && distance_threshold_m <= 0.5F)) {
    return bad("distance_threshold_m must be in (0, 0.5]");
  }
  // PCL ignores the axis constraint when the angle is 0.
  if (!(max_tilt_deg > 0.0F && max_tilt_deg <= 45.0F)) {
    return bad("max_tilt_deg must be in (0, 45]");
  }
  if (!(max_iterations >= 1 && max_iterations <= 100000)) {
    return bad("max_iterations must be in [1, 100000]");
  }
  if (!(min_ground_inliers >= 3 && min_ground_inliers <= 10000000)) {
    return bad("min_ground_inliers must be in [3, 10^7]");
  }
  if (!(min_ground_spread_m >= 0.0F && min_ground_spread_m <= 10.0F)) {
    return bad("min_ground_spread_m must be in [0, 10]");
  }
  if (!(expected_ground_z_m >= -2.0F && expected_ground_z_m <= 2.0F)) {
    return bad("expected_ground_z_m must be in [-2, 2]");
  }
  if (!(max_ground_z_error_m > 0.0F && max_ground_z_error_m <= 2.0F)) {
    return bad("max_ground_z_error_m must be in (0, 2]");
  }
  return core::Status::Ok();
}

core::StatusOr<GroundFilter> GroundFilter::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return GroundFilter(options);
}

GroundFilterResult GroundFilter::Filter(const std::vector<Eigen::Vector3f>& points_base) const {
  GroundFilterResult result;

  Cloud::Ptr input(new Cloud);
  input->reserve(points_base.size());
  const float max_range_sq = options_.max_range_m * options_.max_range_m;
  for (const Eigen::Vector3f& p : points_base) {
    if (p.allFinite() && p.squaredNorm() <= max_range_sq) input->push_back({p.x(), p.y(), p.z()});
  }
  result.input_point_count = static_cast<int>(input->size());

  Cloud::Ptr cloud(new Cloud);
  if (!input->empty()) {
    pcl::VoxelGrid<pcl::PointXYZ> voxel_grid;
    voxel_grid.setInputCloud(input);
    const float leaf = options_.voxel_leaf_size_m;
    voxel_grid.setLeafSize(leaf, leaf, leaf);
    voxel_grid.filter(*cloud);
  }
  result.downsampled_point_count = static_cast<int>(cloud->size());

  // No ground: every downsampled point is an obstacle.
  auto keep_all = [&](GroundFilterResult::Outcome outcome) {
    result.outcome = outcome;
    result.obstacle_points_base.reserve(cloud->size());
    for (const pcl::PointXYZ& p : *cloud) result.obstacle_points_base.push_back(ToEigen(p));
    return std::move(result);
  };
  if (result.downsampled_point_count < options_.min_ground_inliers) {
    return keep_all(GroundFilterResult::Outcome::kTooFewPoints);
  }

  // A plane whose normal is within max_tilt_deg of z ("perpendicular" to the z axis in PCL's
  // naming), refined by least squares on its inliers.
  pcl::SACSegmentation<pcl::PointXYZ> segmentation;
  segmentation.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  segmentation.setMethodType(pcl::SAC_RANSAC);
  segmentation.setAxis(Eigen::Vector3f::UnitZ());
  segmentation.setEpsAngle(static_cast<double>(options_.max_tilt_deg) * std::numbers::pi / 180.0);
  segmentation.setDistanceThreshold(static_cast<double>(options_.distance_threshold_m));
  segmentation.setMaxIterations(options_.max_iterations);
  segmentation.setOptimizeCoefficients(true);
  segmentation.setInputCloud(cloud);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  segmentation.segment(inliers, coefficients);
  if (coefficients.values.size() != 4 ||
      static_cast<int>(inliers.indices.size()) < options_.min_ground_inliers) {
    return keep_all(GroundFilterResult::Outcome::kNoPlane);
  }

  Eigen::Vector4f plane(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                        coefficients.values[3]);
  plane /= plane.head<3>().norm();
  if (plane.z() < 0.0F) plane = -plane;
  // The refit may tilt the plane past the limit RANSAC enforced on its samples.
  const float tilt_deg = std::acos(std::min(1.0F, plane.z())) * 180.0F / std::numbers::pi_v<float>;
  if (tilt_deg > options_.max_tilt_deg) return keep_all(GroundFilterResult::Outcome::kNoPlane);
  result.ground_plane_base = plane;
  if (InPlaneMinorSpread(*cloud, inliers.indices) < options_.min_ground_spread_m) {
    return keep_all(GroundFilterResult::Outcome::kPlaneTooNarrow);
  }
  const float z_at_origin_m = -plane.w() / plane.z();
  if (std::abs(z_at_origin_m - options_.expected_ground_z_m) > options_.max_ground_z_error_m) {
    return keep_all(GroundFilterResult::Outcome::kPlaneOffGround);
  }

  result.outcome = GroundFilterResult::Outcome::kGroundRemoved;
  result.ground_found = true;
  result.ground_inlier_count = static_cast<int>(inliers.indices.size());
  std::vector<bool> is_ground(cloud->size(), false);
  for (int i : inliers.indices) is_ground[static_cast<std::size_t>(i)] = true;
  result.obstacle_points_base.reserve(cloud->size() - inliers.indices.size());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    if (!is_ground[i]) result.obstacle_points_base.push_back(ToEigen((*cloud)[i]));
  }
  return result;
}

}  // namespace autopilot::perception
