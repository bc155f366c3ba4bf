#include "autopilot/perception/camera_model.hpp"

#include <cmath>

namespace autopilot::perception {
namespace {

struct Axes {
  Eigen::Vector3d forward, right, down;
};

Axes OpticalAxes(const PinholeCamera& c) {
  const double cy = std::cos(c.yaw_rad), sy = std::sin(c.yaw_rad);
  const double cp = std::cos(c.pitch_rad), sp = std::sin(c.pitch_rad);
  return {{cy * cp, sy * cp, -sp}, {sy, -cy, 0.0}, {-cy * sp, -sy * sp, -cp}};
}

}  // namespace

Eigen::Vector3d PinholeCamera::Ray(double u, double v) const {
  const Axes a = OpticalAxes(*this);
  return a.forward + ((u - cx_px) / fx_px) * a.right + ((v - cy_px) / fy_px) * a.down;
}

std::optional<Eigen::Vector2d> PinholeCamera::Project(const Eigen::Vector3d& p_base) const {
  const Axes a = OpticalAxes(*this);
  const Eigen::Vector3d d = p_base - Origin();
  const double z = d.dot(a.forward);
  if (!(z > 1e-9)) return std::nullopt;
  return Eigen::Vector2d(cx_px + fx_px * d.dot(a.right) / z, cy_px + fy_px * d.dot(a.down) / z);
}

std::vector<Eigen::Vector3f> DepthToPoints(const PinholeCamera& camera,
                                           const std::vector<float>& depth_m, int stride) {
  std::vector<Eigen::Vector3f> out;
  if (stride < 1 || camera.width <= 0 || camera.height <= 0 ||
      depth_m.size() !=
          static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height)) {
    return out;
  }
  const Eigen::Vector3d o = camera.Origin();
  for (int v = 0; v < camera.height; v += stride) {
    for (int u = 0; u < camera.width; u += stride) {
      const float z = depth_m[static_cast<std::size_t>(v) * static_cast<std::size_t>(camera.width) +
                              static_cast<std::size_t>(u)];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      out.push_back((o + static_cast<double>(z) * camera.Ray(u, v)).cast<float>());
    }
  }
  return out;
}

std::optional<Eigen::Vector3d> PixelToGround(const PinholeCamera& camera, double u, double v,
                                             double max_range_m) {
  const Eigen::Vector3d d = camera.Ray(u, v);
  if (!(d.z() < -1e-9) || !(camera.z_m > 0)) return std::nullopt;
  const double t = -camera.z_m / d.z();
  const Eigen::Vector3d p = camera.Origin() + t * d;
  if ((p - camera.Origin()).head<2>().norm() > max_range_m) return std::nullopt;
  return Eigen::Vector3d(p.x(), p.y(), 0.0);
}

}  // namespace autopilot::perception
