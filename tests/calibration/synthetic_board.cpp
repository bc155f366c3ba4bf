#include "synthetic_board.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace autopilot::calibration::testing {
namespace {

constexpr int kSuper = 3;  // subsamples per pixel side

}  // namespace

cv::Matx33d RotationFromVector(const cv::Vec3d& rvec) {
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  return r;
}

cv::Mat BoardRenderer::CameraMatrix() const {
  return (cv::Mat_<double>(3, 3) << camera_.fx_px, 0.0, camera_.cx_px, 0.0, camera_.fy_px,
          camera_.cy_px, 0.0, 0.0, 1.0);
}

cv::Mat BoardRenderer::Distortion() const {
  return (cv::Mat_<double>(5, 1) << camera_.k1, camera_.k2, camera_.p1, camera_.p2, camera_.k3);
}

BoardRenderer::BoardRenderer(const CameraIntrinsics& camera, const BoardGeometry& board)
    : camera_(camera), board_(board) {
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<size_t>(camera.width_px * camera.height_px * kSuper * kSuper));
  for (int v = 0; v < camera.height_px; ++v) {
    for (int u = 0; u < camera.width_px; ++u) {
      for (int sv = 0; sv < kSuper; ++sv) {
        for (int su = 0; su < kSuper; ++su) {
          // Subsample centres within the pixel whose centre is (u, v).
          pixels.emplace_back(static_cast<float>(u + (su + 0.5) / kSuper - 0.5),
                              static_cast<float>(v + (sv + 0.5) / kSuper - 0.5));
        }
      }
    }
  }
  // Distorted normalised coordinates with the skew taken out (u = fx xd + skew yd + cx), then
  // OpenCV's iterative undistortion with an identity camera matrix.
  for (auto& p : pixels) {
    const double yd = (p.y - camera.cy_px) / camera.fy_px;
    p = cv::Point2f(static_cast<float>((p.x - camera.cx_px - camera.skew_px * yd) / camera.fx_px),
                    static_cast<float>(yd));
  }
  cv::undistortPoints(pixels, rays_, cv::Matx33d::eye(), Distortion(), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-9));
}

GrayImage BoardRenderer::Render(const Pose& pose, double noise_sigma, double blur_sigma_px,
                                std::mt19937& rng) const {
  const cv::Vec3d r1(pose.rotation(0, 0), pose.rotation(1, 0), pose.rotation(2, 0));
  const cv::Vec3d r2(pose.rotation(0, 1), pose.rotation(1, 1), pose.rotation(2, 1));
  const cv::Vec3d n(pose.rotation(0, 2), pose.rotation(1, 2), pose.rotation(2, 2));
  const cv::Vec3d& t = pose.translation_m;
  const double nt = n.dot(t);
  const double sq = board_.square_size_m;
  cv::Mat image(camera_.height_px, camera_.width_px, CV_32F);
  size_t k = 0;
  for (int v = 0; v < camera_.height_px; ++v) {
    for (int u = 0; u < camera_.width_px; ++u) {
      double sum = 0.0;
      for (int s = 0; s < kSuper * kSuper; ++s, ++k) {
        const cv::Vec3d d(rays_[k].x, rays_[k].y, 1.0);
        const double nd = n.dot(d);
        double value = 0.0;
        const double s_m = std::abs(nd) > 1e-12 ? nt / nd : -1.0;
        bool on_board = false;
        double x = 0.0;
        double y = 0.0;
        if (s_m > 0.0) {
          const cv::Vec3d p = s_m * d - t;
          x = r1.dot(p);
          y = r2.dot(p);
          on_board =
              x >= board_.MinX() && x <= board_.MaxX() && y >= board_.MinY() && y <= board_.MaxY();
        }
        if (on_board) {
          const bool inside =
              x >= -sq && x < board_.inner_cols * sq && y >= -sq && y < board_.inner_rows * sq;
          if (inside) {
            const int i = static_cast<int>(std::floor(x / sq)) + 1;
            const int j = static_cast<int>(std::floor(y / sq)) + 1;
            value = ((i + j) % 2 == 0) ? 30.0 : 225.0;
          } else {
            value = 225.0;
          }
        } else {
          // A smooth, dim background so nothing in it looks like a corner.
          value = 90.0 + 25.0 * std::sin(0.011 * u) * std::cos(0.017 * v);
        }
        sum += value;
      }
      image.at<float>(v, u) = static_cast<float>(sum / (kSuper * kSuper));
    }
  }
  if (blur_sigma_px > 0.0) cv::GaussianBlur(image, image, cv::Size(0, 0), blur_sigma_px);
  std::normal_distribution<double> noise(0.0, noise_sigma);
  GrayImage out;
  out.width_px = camera_.width_px;
  out.height_px = camera_.height_px;
  out.pixels.resize(static_cast<size_t>(out.width_px * out.height_px));
  for (int v = 0; v < out.height_px; ++v) {
    for (int u = 0; u < out.width_px; ++u) {
      const double g = image.at<float>(v, u) + noise(rng);
      out.pixels[static_cast<size_t>(v * out.width_px + u)] =
          static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  }
  return out;
}

bool BoardRenderer::FullyVisible(const Pose& pose, double margin_px) const {
  std::vector<cv::Point3d> outline;
  const int n = 12;
  for (int i = 0; i <= n; ++i) {
    const double a = static_cast<double>(i) / n;
    const double x = board_.MinX() + a * (board_.MaxX() - board_.MinX());
    const double y = board_.MinY() + a * (board_.MaxY() - board_.MinY());
    outline.emplace_back(x, board_.MinY(), 0.0);
    outline.emplace_back(x, board_.MaxY(), 0.0);
    outline.emplace_back(board_.MinX(), y, 0.0);
    outline.emplace_back(board_.MaxX(), y, 0.0);
  }
  for (const auto& p : outline) {
    const cv::Vec3d c = pose.rotation * cv::Vec3d(p.x, p.y, p.z) + pose.translation_m;
    if (c[2] < 0.05) return false;
  }
  cv::Vec3d rvec;
  cv::Rodrigues(pose.rotation, rvec);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(outline, rvec, pose.translation_m, CameraMatrix(), Distortion(), projected);
  for (const auto& q : projected) {
    if (q.x < margin_px || q.y < margin_px || q.x > camera_.width_px - 1 - margin_px ||
        q.y > camera_.height_px - 1 - margin_px) {
      return false;
    }
  }
  return true;
}

Pose RandomBoardPose(const BoardGeometry& board, double min_distance_m, double max_distance_m,
                     double max_tilt_rad, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> distance(min_distance_m, max_distance_m);
  // Tilt about x and y, a free roll about the optical axis (a quarter turn either way).
  const cv::Matx33d tilt = RotationFromVector(
      cv::Vec3d(max_tilt_rad * unit(rng), max_tilt_rad * unit(rng), 0.4 * unit(rng)));
  const cv::Vec3d centre_board(0.5 * (board.inner_cols - 1) * board.square_size_m,
                               0.5 * (board.inner_rows - 1) * board.square_size_m, 0.0);
  const double d = distance(rng);
  const cv::Vec3d centre_camera(0.3 * d * unit(rng), 0.22 * d * unit(rng), d);
  Pose pose;
  pose.rotation = tilt;
  pose.translation_m = centre_camera - tilt * centre_board;
  return pose;
}

std::vector<LidarReturn> ScanBoard(const Pose& camera_from_board, const Pose& camera_from_lidar,
                                   const BoardGeometry& board, double noise_m, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, noise_m);
  // board_from_lidar = board_from_camera * camera_from_lidar.
  const cv::Matx33d rbt = camera_from_board.rotation.t();
  const cv::Matx33d r = rbt * camera_from_lidar.rotation;
  const cv::Vec3d o = rbt * (camera_from_lidar.translation_m - camera_from_board.translation_m);
  std::vector<LidarReturn> scan;
  for (int i = 0; i < 720; ++i) {
    const double a = -M_PI + i * (M_PI / 360.0);
    const cv::Vec3d d = r * cv::Vec3d(std::cos(a), std::sin(a), 0.0);
    double range = 6.0;
    if (std::abs(d[2]) > 1e-9) {
      const double s = -o[2] / d[2];
      const cv::Vec3d hit = o + s * d;
      if (s > 0.0 && hit[0] >= board.MinX() && hit[0] <= board.MaxX() && hit[1] >= board.MinY() &&
          hit[1] <= board.MaxY()) {
        range = s;
      }
    }
    scan.push_back({a, range + noise(rng)});
  }
  return scan;
}

}  // namespace autopilot::calibration::testing
