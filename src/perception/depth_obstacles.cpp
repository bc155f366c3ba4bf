#include "autopilot/perception/depth_obstacles.hpp"

#include <cmath>

namespace autopilot::perception {

core::Status DepthObstacles::Options::Validate() const {
  if (stride < 1 || stride > 16) return core::InvalidArgumentError("stride must be in [1, 16]");
  if (!(min_height_m >= 0.0F && min_height_m <= 1.0F))
    return core::InvalidArgumentError("min_height_m must be in [0, 1]");
  if (!(max_height_m > min_height_m && max_height_m <= 5.0F))
    return core::InvalidArgumentError("max_height_m must be in (min_height_m, 5]");
  return ground.Validate();
}

core::StatusOr<DepthObstacles> DepthObstacles::Create(const PinholeCamera& camera,
                                                      const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  if (camera.width <= 0 || camera.height <= 0 || !(camera.fx_px > 0) || !(camera.fy_px > 0))
    return core::InvalidArgumentError("the camera needs a positive size and focal length");
  auto filter = GroundFilter::Create(options.ground);
  if (!filter.ok()) return filter.status();
  return DepthObstacles(camera, options, std::move(filter).value());
}

DepthObstacleResult DepthObstacles::Detect(const std::vector<float>& depth_m) const {
  DepthObstacleResult out;
  if (depth_m.size() !=
      static_cast<std::size_t>(camera_.width) * static_cast<std::size_t>(camera_.height)) {
    out.note = "depth image size does not match the camera";
    return out;
  }
  const std::vector<Eigen::Vector3f> pts = DepthToPoints(camera_, depth_m, options_.stride);
  out.depth_points = static_cast<int>(pts.size());
  if (pts.empty()) {
    out.note = "no depth returns";
    return out;
  }
  const GroundFilterResult g = filter_.Filter(pts);
  out.ground_found = g.ground_found;
  // Height above the ground plane where there is one, above z = 0 otherwise.
  Eigen::Vector4f plane(0.0F, 0.0F, 1.0F, 0.0F);
  if (g.ground_found) plane = g.ground_plane_base;
  for (const Eigen::Vector3f& p : g.obstacle_points_base) {
    const float h = plane.head<3>().dot(p) + plane(3);
    if (h >= options_.min_height_m && h <= options_.max_height_m)
      out.obstacle_points_base.push_back(p);
  }
  if (out.obstacle_points_base.empty()) out.note = "no obstacle in view";
  return out;
}

}  // namespace autopilot::perception
