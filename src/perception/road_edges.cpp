#include "autopilot/perception/road_edges.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

namespace autopilot::perception {

RoadEdgePoints FindRoadEdges(const PinholeCamera& camera, std::span<const std::uint8_t> road_mask,
                             std::span<const float> depth_m, const RoadEdgeOptions& options) {
  RoadEdgePoints out;
  const int w = camera.width, h = camera.height;
  if (w < 3 || h < 3) return out;
  const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (road_mask.size() != n || (!depth_m.empty() && depth_m.size() != n)) return out;
  const bool with_depth = !depth_m.empty();
  const Eigen::Vector3d origin = camera.Origin();
  // A pixel's point: back-projected depth, or its ray on the ground plane.
  const auto point = [&](int u, int v) -> std::optional<Eigen::Vector3d> {
    if (!with_depth) return PixelToGround(camera, u, v, options.max_range_m + 1.0);
    const float z = depth_m[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) +
                            static_cast<std::size_t>(u)];
    if (!(z > 0.0f) || !std::isfinite(z)) return std::nullopt;
    return origin + static_cast<double>(z) * camera.Ray(u, v);
  };
  const auto on_ground = [&](const std::optional<Eigen::Vector3d>& p) {
    return p && std::abs(p->z()) <= options.max_height_m;
  };
  const auto road = [&](int u, int v) {
    return road_mask[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) +
                     static_cast<std::size_t>(u)] != 0;
  };
  constexpr int kDu[4] = {1, -1, 0, 0};
  constexpr int kDv[4] = {0, 0, 1, -1};
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      if (!road(u, v)) continue;
      int edge = -1;
      for (int k = 0; k < 4 && edge < 0; ++k) {
        if (!road(u + kDu[k], v + kDv[k])) edge = k;
      }
      if (edge < 0) continue;
      const std::optional<Eigen::Vector3d> p = point(u, v);
      if (!p) continue;
      const std::optional<Eigen::Vector3d> beyond = point(u + kDu[edge], v + kDv[edge]);
      if (!beyond || (with_depth && (!on_ground(p) || !on_ground(beyond)))) continue;
      const double range = std::hypot(p->x() - origin.x(), p->y() - origin.y());
      if (range < options.min_range_m || range > options.max_range_m) continue;
      // Outward: towards every not-road neighbour's ray on the ground, summed.
      Eigen::Vector2d dir = Eigen::Vector2d::Zero();
      for (int k = 0; k < 4; ++k) {
        if (road(u + kDu[k], v + kDv[k])) continue;
        const auto q = PixelToGround(camera, u + kDu[k], v + kDv[k], 1e3);
        const auto c = PixelToGround(camera, u, v, 1e3);
        if (q && c) dir += (*q - *c).head<2>().normalized();
      }
      if (!(dir.norm() > 1e-9)) continue;
      out.points.emplace_back(p->x(), p->y());
      out.outward.push_back(dir.normalized());
    }
  }
  return out;
}

RoadBoundaryPoints FindRoadBoundary(const PinholeCamera& camera,
                                    std::span<const std::uint8_t> road_mask,
                                    std::span<const float> road_probability,
                                    std::span<const float> depth_m,
                                    const RoadBoundaryOptions& options) {
  RoadBoundaryPoints out;
  const int w = camera.width, h = camera.height;
  if (w < 1 || h < 1) return out;
  const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (road_mask.size() != n || (!depth_m.empty() && depth_m.size() != n) ||
      (!road_probability.empty() && road_probability.size() != n))
    return out;
  const Eigen::Vector3d origin = camera.Origin();
  const int step = std::max(1, options.column_step_px);
  for (int u = 0; u < w; u += step) {
    for (int v = h - 1; v >= 0; --v) {
      const std::size_t i =
          static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      std::optional<Eigen::Vector3d> p;
      if (depth_m.empty()) {
        p = PixelToGround(camera, u, v, options.max_range_m + 1.0);
      } else if (depth_m[i] > 0.0f && std::isfinite(depth_m[i])) {
        p = origin + static_cast<double>(depth_m[i]) * camera.Ray(u, v);
      }
      if (!p) continue;  // no return (nearer than the camera's range), or above the horizon
      const double range = std::hypot(p->x() - origin.x(), p->y() - origin.y());
      if (range < options.min_range_m) continue;
      if (range > options.max_range_m) break;
      if (road_mask[i] != 0) continue;
      const float confidence = road_probability.empty() ? 1.0f : 1.0f - road_probability[i];
      if (confidence >= options.min_confidence) {
        out.points.emplace_back(p->x(), p->y());
        out.confidence.push_back(confidence);
      }
      break;
    }
  }
  return out;
}

}  // namespace autopilot::perception
