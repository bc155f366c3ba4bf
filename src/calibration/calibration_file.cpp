#include "autopilot/calibration/calibration_file.hpp"

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

namespace autopilot::calibration {
namespace {

constexpr const char* kAxes[3] = {"x", "y", "z"};

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  std::string s = buf;
  // TOML needs a decimal point or exponent for a float.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string Line(const std::string& key, double v) { return key + " = " + Num(v) + "\n"; }
std::string Line(const std::string& key, int v) { return key + " = " + std::to_string(v) + "\n"; }

std::string Header(const char* block, const std::string& comment) {
  std::string out;
  if (!comment.empty()) out += "# " + comment + "\n";
  return out + "[" + block + "]\n";
}

// Reads keys of one block; a block that is present must have every key.
class BlockReader {
 public:
  BlockReader(core::ConfigReader& r, std::string block) : r_(r), block_(std::move(block)) {}
  void Double(const std::string& key, double* v, double lo, double hi) {
    const std::string full = block_ + "." + key;
    if (!r_.Has(full)) {
      r_.AddError(full, "is missing from the [" + block_ + "] block");
      return;
    }
    r_.Read(full, v, lo, hi);
  }
  void Int(const std::string& key, int* v, int lo, int hi) {
    const std::string full = block_ + "." + key;
    if (!r_.Has(full)) {
      r_.AddError(full, "is missing from the [" + block_ + "] block");
      return;
    }
    r_.Read(full, v, lo, hi);
  }
  void Vector(const std::string& prefix, const std::string& suffix, Eigen::Vector3d* v, double lo,
              double hi) {
    for (int i = 0; i < 3; ++i) Double(prefix + kAxes[i] + suffix, &(*v)(i), lo, hi);
  }
  void Matrix(const std::string& prefix, Eigen::Matrix3d* m, double lo, double hi) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        Double(prefix + kAxes[i] + kAxes[j], &(*m)(i, j), lo, hi);
      }
    }
  }

 private:
  core::ConfigReader& r_;
  std::string block_;
};

std::string VectorLines(const std::string& prefix, const std::string& suffix,
                        const Eigen::Vector3d& v) {
  std::string out;
  for (int i = 0; i < 3; ++i) out += Line(prefix + kAxes[i] + suffix, v(i));
  return out;
}

std::string MatrixLines(const std::string& prefix, const Eigen::Matrix3d& m) {
  std::string out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out += Line(prefix + kAxes[i] + kAxes[j], m(i, j));
  }
  return out;
}

}  // namespace

std::string CameraBlock(const CameraIntrinsics& k, const std::string& comment) {
  return Header("camera", comment) + Line("width_px", k.width_px) + Line("height_px", k.height_px) +
         Line("fx_px", k.fx_px) + Line("fy_px", k.fy_px) + Line("cx_px", k.cx_px) +
         Line("cy_px", k.cy_px) + Line("skew_px", k.skew_px) + Line("k1", k.k1) + Line("k2", k.k2) +
         Line("p1", k.p1) + Line("p2", k.p2) + Line("k3", k.k3);
}

std::string CameraLidarBlock(const Eigen::Isometry3d& t, const std::string& comment) {
  const Eigen::Quaterniond q(t.linear());
  return Header("camera_lidar", comment) +
         "# camera_from_lidar: p_camera = R p_lidar + t (camera optical frame, lidar REP 103)\n" +
         Line("translation_x_m", t.translation().x()) +
         Line("translation_y_m", t.translation().y()) +
         Line("translation_z_m", t.translation().z()) + Line("rotation_qw", q.w()) +
         Line("rotation_qx", q.x()) + Line("rotation_qy", q.y()) + Line("rotation_qz", q.z());
}

std::string ImuBlock(const std::optional<Eigen::Vector3d>& gyro_bias_radps,
                     const std::optional<AccelCorrection>& accel, const std::string& comment) {
  std::string out = Header("imu", comment);
  if (gyro_bias_radps) out += VectorLines("gyro_bias_", "_radps", *gyro_bias_radps);
  if (accel) {
    out += "# a = T (a_raw - bias)\n";
    out += VectorLines("accel_bias_", "_mps2", accel->bias_mps2);
    out += MatrixLines("accel_t_", accel->transform);
  }
  return out;
}

std::string MagnetometerBlock(const MagCorrection& m, const std::string& comment) {
  return Header("magnetometer", comment) + "# m = A (m_raw - hard_iron)\n" +
         VectorLines("hard_iron_", "_ut", m.hard_iron_ut) + MatrixLines("soft_iron_", m.soft_iron) +
         Line("field_strength_ut", m.field_strength_ut);
}

std::string SteeringBlock(const SteeringCorrection& s, const std::string& comment) {
  return Header("steering", comment) + Line("servo_centre_ticks", s.servo_centre_ticks) +
         Line("servo_left_ticks", s.servo_left_ticks) +
         Line("servo_right_ticks", s.servo_right_ticks) +
         Line("steering_left_mrad", s.steering_left_mrad) +
         Line("steering_right_mrad", s.steering_right_mrad) +
         Line("forward_deadband_permille", s.forward_deadband_permille) +
         Line("forward_mps_per_permille", s.forward_mps_per_permille) +
         Line("reverse_deadband_permille", s.reverse_deadband_permille) +
         Line("reverse_mps_per_permille", s.reverse_mps_per_permille);
}

core::StatusOr<CalibrationFile> ReadCalibrationFile(const core::ConfigFile& file) {
  core::ConfigReader r(file);
  CalibrationFile out;
  if (r.Has("camera")) {
    BlockReader b(r, "camera");
    CameraIntrinsics k;
    b.Int("width_px", &k.width_px, 1, 100000);
    b.Int("height_px", &k.height_px, 1, 100000);
    b.Double("fx_px", &k.fx_px, 1e-6, 1e6);
    b.Double("fy_px", &k.fy_px, 1e-6, 1e6);
    b.Double("cx_px", &k.cx_px, -1e6, 1e6);
    b.Double("cy_px", &k.cy_px, -1e6, 1e6);
    b.Double("skew_px", &k.skew_px, -1e6, 1e6);
    b.Double("k1", &k.k1, -1e3, 1e3);
    b.Double("k2", &k.k2, -1e3, 1e3);
    b.Double("p1", &k.p1, -1e3, 1e3);
    b.Double("p2", &k.p2, -1e3, 1e3);
    b.Double("k3", &k.k3, -1e3, 1e3);
    out.camera = k;
  }
  if (r.Has("camera_lidar")) {
    BlockReader b(r, "camera_lidar");
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    b.Vector("translation_", "_m", &t, -100.0, 100.0);
    double q[4] = {1, 0, 0, 0};
    b.Double("rotation_qw", &q[0], -1.0, 1.0);
    b.Double("rotation_qx", &q[1], -1.0, 1.0);
    b.Double("rotation_qy", &q[2], -1.0, 1.0);
    b.Double("rotation_qz", &q[3], -1.0, 1.0);
    const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    if (std::abs(quat.norm() - 1.0) > 1e-3) {
      r.AddError("camera_lidar.rotation_qw",
                 "rotation quaternion is not unit (norm " + std::to_string(quat.norm()) + ")");
    }
    Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
    iso.linear() = quat.normalized().toRotationMatrix();
    iso.translation() = t;
    out.camera_from_lidar = iso;
  }
  if (r.Has("imu.gyro_bias_x_radps") || r.Has("imu.gyro_bias_y_radps") ||
      r.Has("imu.gyro_bias_z_radps")) {
    BlockReader b(r, "imu");
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    b.Vector("gyro_bias_", "_radps", &g, -10.0, 10.0);
    out.gyro_bias_radps = g;
  }
  if (r.Has("imu.accel_bias_x_mps2") || r.Has("imu.accel_t_xx")) {
    BlockReader b(r, "imu");
    AccelCorrection a;
    b.Vector("accel_bias_", "_mps2", &a.bias_mps2, -50.0, 50.0);
    b.Matrix("accel_t_", &a.transform, -10.0, 10.0);
    out.accel = a;
  }
  if (r.Has("magnetometer")) {
    BlockReader b(r, "magnetometer");
    MagCorrection m;
    b.Vector("hard_iron_", "_ut", &m.hard_iron_ut, -5000.0, 5000.0);
    b.Matrix("soft_iron_", &m.soft_iron, -10.0, 10.0);
    b.Double("field_strength_ut", &m.field_strength_ut, 1e-3, 5000.0);
    out.magnetometer = m;
  }
  if (r.Has("steering")) {
    BlockReader b(r, "steering");
    SteeringCorrection s;
    b.Int("servo_centre_ticks", &s.servo_centre_ticks, 0, 4095);
    b.Int("servo_left_ticks", &s.servo_left_ticks, 0, 4095);
    b.Int("servo_right_ticks", &s.servo_right_ticks, 0, 4095);
    b.Int("steering_left_mrad", &s.steering_left_mrad, 1, 1570);
    b.Int("steering_right_mrad", &s.steering_right_mrad, -1570, -1);
    b.Double("forward_deadband_permille", &s.forward_deadband_permille, 0.0, 1000.0);
    b.Double("forward_mps_per_permille", &s.forward_mps_per_permille, 1e-9, 1.0);
    b.Double("reverse_deadband_permille", &s.reverse_deadband_permille, -1000.0, 0.0);
    b.Double("reverse_mps_per_permille", &s.reverse_mps_per_permille, 1e-9, 1.0);
    out.steering = s;
  }
  AUTOPILOT_RETURN_IF_ERROR(r.Finish());
  return out;
}

}  // namespace autopilot::calibration
