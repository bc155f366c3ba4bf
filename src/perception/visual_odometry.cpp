#include "autopilot/perception/visual_odometry.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace autopilot::perception {

core::Status RgbdOdometry::Options::Validate() const {
  const auto bad = [](const char* w) { return core::InvalidArgumentError(w); };
  if (max_features < 50 || max_features > 10000) return bad("max_features must be in [50, 10000]");
  if (min_features < 10 || min_features > max_features)
    return bad("min_features must be in [10, max_features]");
  if (min_inliers < 6 || min_inliers > 10000) return bad("min_inliers must be in [6, 10000]");
  if (!(min_inlier_ratio >= 0 && min_inlier_ratio <= 1)) return bad("min_inlier_ratio in [0, 1]");
  if (!(ratio_test > 0 && ratio_test <= 1)) return bad("ratio_test must be in (0, 1]");
  if (!(reprojection_px > 0 && reprojection_px <= 20)) return bad("reprojection_px in (0, 20]");
  if (!(min_depth_m >= 0 && max_depth_m > min_depth_m))
    return bad("need 0 <= min_depth < max_depth");
  if (!(stddev_xy_m > 0 && stddev_yaw_rad > 0 && reference_inliers > 0))
    return bad("the covariance floors must be positive");
  return core::Status::Ok();
}

struct RgbdOdometry::Impl {
  PinholeCamera camera;
  Options options;
  cv::Ptr<cv::ORB> orb;
  cv::BFMatcher matcher{cv::NORM_HAMMING};
  cv::Mat k;
  Eigen::Matrix4d base_from_camera = Eigen::Matrix4d::Identity();
  bool has_previous = false;
  std::vector<cv::KeyPoint> prev_keys;
  cv::Mat prev_desc;
  std::vector<float> prev_depth;
};

RgbdOdometry::RgbdOdometry(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RgbdOdometry::~RgbdOdometry() = default;

core::StatusOr<std::unique_ptr<RgbdOdometry>> RgbdOdometry::Create(const PinholeCamera& camera,
                                                                   const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  if (camera.width < 16 || camera.height < 16 || !(camera.fx_px > 0) || !(camera.fy_px > 0))
    return core::InvalidArgumentError("visual odometry needs a camera of at least 16x16 px");
  auto impl = std::make_unique<Impl>();
  impl->camera = camera;
  impl->options = options;
  // A low FAST threshold: grass and asphalt are low-contrast, and the ratio test and RANSAC sort
  // the weak corners out.
  impl->orb = cv::ORB::create(options.max_features, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                              options.fast_threshold);
  impl->k = (cv::Mat_<double>(3, 3) << camera.fx_px, 0, camera.cx_px, 0, camera.fy_px, camera.cy_px,
             0, 0, 1);
  // Optical axes in base_link: x right, y down, z forward (camera_model.cpp).
  const Eigen::Vector3d f = camera.Ray(camera.cx_px, camera.cy_px);
  const Eigen::Vector3d r = camera.Ray(camera.cx_px + 1.0, camera.cy_px) - f;
  const Eigen::Vector3d d = camera.Ray(camera.cx_px, camera.cy_px + 1.0) - f;
  impl->base_from_camera.block<3, 1>(0, 0) = (r * camera.fx_px).normalized();
  impl->base_from_camera.block<3, 1>(0, 1) = (d * camera.fy_px).normalized();
  impl->base_from_camera.block<3, 1>(0, 2) = f.normalized();
  impl->base_from_camera.block<3, 1>(0, 3) = camera.Origin();
  return std::unique_ptr<RgbdOdometry>(new RgbdOdometry(std::move(impl)));
}

void RgbdOdometry::Restart() { impl_->has_previous = false; }

VoResult RgbdOdometry::Process(const std::vector<std::uint8_t>& rgb,
                               const std::vector<float>& depth_m) {
  Impl& m = *impl_;
  const Options& o = m.options;
  VoResult out;
  const int w = m.camera.width, h = m.camera.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (rgb.size() != 3 * n || depth_m.size() != n) {
    out.reason = "image size does not match the camera";
    return out;
  }
  cv::Mat colour(h, w, CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat gray;
  cv::cvtColor(colour, gray, cv::COLOR_RGB2GRAY);
  std::vector<cv::KeyPoint> keys;
  cv::Mat desc;
  const double mean = cv::mean(gray)[0];
  cv::Mat lap;
  cv::Laplacian(gray, lap, CV_64F);
  cv::Scalar lm, ls;
  cv::meanStdDev(lap, lm, ls);
  char why[128];
  const auto keep = [&](const std::string& reason) {
    m.prev_keys = std::move(keys);
    m.prev_desc = desc;
    m.prev_depth = depth_m;
    m.has_previous = true;
    out.reason = reason;
    return out;
  };
  if (mean < o.min_mean_intensity) {
    std::snprintf(why, sizeof(why), "too dark: mean intensity %.0f < %.0f", mean,
                  o.min_mean_intensity);
    m.has_previous = false;
    out.reason = why;
    return out;
  }
  if (ls[0] * ls[0] < o.min_laplacian_var) {
    std::snprintf(why, sizeof(why), "blurred: Laplacian variance %.1f < %.1f", ls[0] * ls[0],
                  o.min_laplacian_var);
    m.has_previous = false;
    out.reason = why;
    return out;
  }
  m.orb->detectAndCompute(gray, cv::noArray(), keys, desc);
  out.features = static_cast<int>(keys.size());
  if (out.features < o.min_features) {
    std::snprintf(why, sizeof(why), "featureless: %d ORB features < %d", out.features,
                  o.min_features);
    m.has_previous = false;
    out.reason = why;
    return out;
  }
  if (!m.has_previous) return keep("first frame");
  std::vector<std::vector<cv::DMatch>> knn;
  m.matcher.knnMatch(m.prev_desc, desc, knn, 2);
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
  for (const auto& pair : knn) {
    if (pair.size() < 2 || pair[0].distance > o.ratio_test * pair[1].distance) continue;
    const cv::KeyPoint& p = m.prev_keys[static_cast<std::size_t>(pair[0].queryIdx)];
    const int u = static_cast<int>(std::lround(p.pt.x)), v = static_cast<int>(std::lround(p.pt.y));
    if (u < 0 || v < 0 || u >= w || v >= h) continue;
    const float z = m.prev_depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) +
                                 static_cast<std::size_t>(u)];
    if (!(z >= o.min_depth_m && z <= o.max_depth_m)) continue;
    object.emplace_back(static_cast<float>((p.pt.x - m.camera.cx_px) / m.camera.fx_px * z),
                        static_cast<float>((p.pt.y - m.camera.cy_px) / m.camera.fy_px * z), z);
    image.push_back(keys[static_cast<std::size_t>(pair[0].trainIdx)].pt);
  }
  out.matches = static_cast<int>(object.size());
  if (out.matches < o.min_inliers) {
    std::snprintf(why, sizeof(why), "too few matches with depth: %d < %d", out.matches,
                  o.min_inliers);
    return keep(why);
  }
  // RANSAC over SQPnP's globally optimal minimal fits (iterative PnP can fall into the mirror
  // solution of a mostly planar scene, the ground), then Levenberg-Marquardt on the inliers.
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  bool ok =
      cv::solvePnPRansac(object, image, m.k, cv::noArray(), rvec, tvec, false, 200,
                         static_cast<float>(o.reprojection_px), 0.999, inliers, cv::SOLVEPNP_SQPNP);
  if (ok && inliers.size() >= 6) {
    std::vector<cv::Point3f> in_obj;
    std::vector<cv::Point2f> in_img;
    for (int i : inliers) {
      in_obj.push_back(object[static_cast<std::size_t>(i)]);
      in_img.push_back(image[static_cast<std::size_t>(i)]);
    }
    cv::solvePnPRefineLM(in_obj, in_img, m.k, cv::noArray(), rvec, tvec);
  }
  out.inliers = static_cast<int>(inliers.size());
  if (!ok || out.inliers < o.min_inliers ||
      out.inliers < o.min_inlier_ratio * static_cast<double>(out.matches)) {
    std::snprintf(why, sizeof(why), "PnP: %d inliers of %d matches", out.inliers, out.matches);
    return keep(why);
  }
  // The current camera from the previous one, then base_link(current) in base_link(previous).
  cv::Mat rot;
  cv::Rodrigues(rvec, rot);
  Eigen::Matrix3d r;
  cv::cv2eigen(rot, r);
  Eigen::Vector3d t;
  cv::cv2eigen(tvec, t);
  Eigen::Matrix4d cur_from_prev = Eigen::Matrix4d::Identity();
  cur_from_prev.block<3, 3>(0, 0) = r;
  cur_from_prev.block<3, 1>(0, 3) = t;
  const Eigen::Matrix4d prev_from_cur = cur_from_prev.inverse();
  const Eigen::Matrix4d base = m.base_from_camera * prev_from_cur * m.base_from_camera.inverse();
  out.dx_m = base(0, 3);
  out.dy_m = base(1, 3);
  out.dyaw_rad = std::atan2(base(1, 0), base(0, 0));
  // A step the robot cannot make between two frames is a wrong solution, not motion.
  if (std::hypot(out.dx_m, out.dy_m) > o.max_step_m || std::abs(out.dyaw_rad) > o.max_step_rad ||
      std::abs(base(2, 3)) > o.max_step_m) {
    std::snprintf(why, sizeof(why), "implausible step (%.2f m, %.2f rad) from %d inliers",
                  std::hypot(out.dx_m, out.dy_m), out.dyaw_rad, out.inliers);
    out.dx_m = out.dy_m = out.dyaw_rad = 0.0;
    return keep(why);
  }
  const double scale = std::sqrt(static_cast<double>(o.reference_inliers) / out.inliers);
  out.covariance.setZero();
  out.covariance(0, 0) = out.covariance(1, 1) = std::pow(o.stddev_xy_m * scale, 2);
  out.covariance(2, 2) = std::pow(o.stddev_yaw_rad * scale, 2);
  out.valid = true;
  keep("");
  return out;
}

}  // namespace autopilot::perception
