#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/calibration/camera_intrinsics.hpp"
#include "autopilot/calibration/camera_lidar.hpp"
#include "autopilot/calibration/csv_table.hpp"
#include "autopilot/calibration/imu_calibration.hpp"
#include "autopilot/calibration/sphere_fit.hpp"
#include "autopilot/calibration/steering_calibration.hpp"
#include "autopilot/calibration/tools.hpp"

namespace autopilot::calibration {
namespace {

namespace fs = std::filesystem;

std::string Fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

core::StatusOr<std::string> ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return core::NotFoundError("cannot open " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

core::StatusOr<CsvTable> ReadCsv(const std::string& path) {
  auto text = ReadText(path);
  if (!text.ok()) return text.status();
  auto table = ParseCsv(*text);
  if (!table.ok()) return core::InvalidArgumentError(path + ": " + table.status().message());
  return table;
}

// A column by header name, or by 0-based index when `name` is a number.
core::StatusOr<size_t> ColumnIndex(const CsvTable& t, const std::string& name) {
  if (!name.empty() && std::all_of(name.begin(), name.end(), ::isdigit)) {
    const size_t i = std::stoul(name);
    if (i >= t.rows.front().size()) {
      return core::InvalidArgumentError("column " + name + " beyond the " +
                                        std::to_string(t.rows.front().size()) + " columns");
    }
    return i;
  }
  auto c = t.Column(name);
  if (!c.ok()) return c.status();
  return static_cast<size_t>(*c);
}

int WriteBlock(const std::string& block, const std::string& path, std::ostream& out,
               std::ostream& err) {
  if (path.empty()) {
    out << block;
    return 0;
  }
  std::ofstream f(path);
  f << block;
  if (!f) {
    err << "autopilot: cannot write " << path << "\n";
    return 2;
  }
  out << "wrote " << path << "\n";
  return 0;
}

int Fail(const core::Status& s, std::ostream& err, int code) {
  err << "autopilot: " << s.ToString() << "\n";
  return code;
}

core::StatusOr<GrayImage> LoadGray(const std::string& path) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) return core::InvalidArgumentError("cannot read image " + path);
  GrayImage g;
  g.width_px = m.cols;
  g.height_px = m.rows;
  g.pixels.resize(static_cast<size_t>(m.cols) * static_cast<size_t>(m.rows));
  for (int r = 0; r < m.rows; ++r) {
    std::copy(m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + m.cols,
              g.pixels.begin() + static_cast<std::ptrdiff_t>(r) * m.cols);
  }
  return g;
}

std::vector<std::string> ExpandImages(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const auto& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> here;
      for (const auto& e : fs::directory_iterator(in, ec)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp") {
          here.push_back(e.path().string());
        }
      }
      std::sort(here.begin(), here.end());
      files.insert(files.end(), here.begin(), here.end());
    } else {
      files.push_back(in);
    }
  }
  return files;
}

}  // namespace

int RunCameraCalibration(const CameraToolArgs& args, std::ostream& out, std::ostream& err) {
  CameraCalibrator::Options options;
  options.board_inner_cols = args.board_inner_cols;
  options.board_inner_rows = args.board_inner_rows;
  options.square_size_m = args.square_size_m;
  options.max_edge_width_px = args.max_edge_width_px;
  options.estimate_k3 = args.estimate_k3;
  options.estimate_skew = args.estimate_skew;
  auto calibrator = CameraCalibrator::Create(options);
  if (!calibrator.ok()) return Fail(calibrator.status(), err, 2);
  const std::vector<std::string> files = ExpandImages(args.images);
  std::vector<GrayImage> images;
  for (const auto& f : files) {
    auto g = LoadGray(f);
    if (!g.ok()) err << "autopilot: " << g.status().message() << " (skipped)\n";
    images.push_back(g.ok() ? std::move(g).value() : GrayImage{});
  }
  auto result = calibrator->Calibrate(images);
  if (!result.ok()) return Fail(result.status(), err, 1);
  for (const auto& r : result->images) {
    out << files[static_cast<size_t>(r.index)] << ": ";
    if (r.detection.accepted) {
      out << "rms " << Fmt(r.rms_reprojection_px, 3) << " px, edge width "
          << Fmt(r.detection.edge_width_px, 2) << " px\n";
    } else {
      out << "rejected: " << r.detection.reason << "\n";
    }
  }
  const CameraIntrinsics& k = result->intrinsics;
  out << "camera " << k.width_px << " x " << k.height_px << ": fx " << Fmt(k.fx_px, 2) << " fy "
      << Fmt(k.fy_px, 2) << " cx " << Fmt(k.cx_px, 2) << " cy " << Fmt(k.cy_px, 2) << " k1 "
      << Fmt(k.k1, 5) << " k2 " << Fmt(k.k2, 5) << " p1 " << Fmt(k.p1, 6) << " p2 " << Fmt(k.p2, 6)
      << " k3 " << Fmt(k.k3, 5) << " skew " << Fmt(k.skew_px, 3) << "; rms "
      << Fmt(result->rms_reprojection_px, 3) << " px over " << result->num_accepted << " of "
      << images.size() << " views\n";
  return WriteBlock(
      CameraBlock(k, "autopilot calibrate camera: " + std::to_string(result->num_accepted) +
                         " views, rms " + Fmt(result->rms_reprojection_px, 3) + " px"),
      args.out_path, out, err);
}

int RunCameraLidarCalibration(const CameraLidarToolArgs& args, std::ostream& out,
                              std::ostream& err) {
  auto camera_file = core::ConfigFile::Load(args.camera_file);
  if (!camera_file.ok()) return Fail(camera_file.status(), err, 2);
  auto cal = ReadCalibrationFile(*camera_file);
  if (!cal.ok()) return Fail(cal.status(), err, 2);
  if (!cal->camera) {
    err << "autopilot: " << args.camera_file << " has no [camera] block\n";
    return 2;
  }
  CameraCalibrator::Options board;
  board.board_inner_cols = args.board_inner_cols;
  board.board_inner_rows = args.board_inner_rows;
  board.square_size_m = args.square_size_m;
  auto detector = CameraCalibrator::Create(board);
  if (!detector.ok()) return Fail(detector.status(), err, 2);
  CameraLidarCalibrator::Options options;
  options.min_angle_rad = args.min_angle_rad;
  options.max_angle_rad = args.max_angle_rad;
  options.min_range_m = args.min_range_m;
  options.max_range_m = args.max_range_m;
  auto calibrator = CameraLidarCalibrator::Create(options);
  if (!calibrator.ok()) return Fail(calibrator.status(), err, 2);

  std::vector<std::string> images;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(args.poses_dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("pose_", 0) == 0 && e.path().extension() == ".png") {
      images.push_back(e.path().string());
    }
  }
  if (ec) return Fail(core::NotFoundError("cannot list " + args.poses_dir), err, 2);
  std::sort(images.begin(), images.end());
  std::vector<BoardObservation> observations;
  for (const auto& image_path : images) {
    const std::string scan_path = fs::path(image_path).replace_extension(".csv").string();
    auto image = LoadGray(image_path);
    auto scan = ReadCsv(scan_path);
    if (!image.ok() || !scan.ok()) {
      err << "autopilot: " << image_path << ": "
          << (image.ok() ? scan.status().message() : image.status().message()) << " (skipped)\n";
      continue;
    }
    const CheckerboardDetection d = detector->Detect(*image);
    ImageReport pose;
    const core::Status s = detector->EstimatePose(d, *cal->camera, &pose);
    if (!s.ok()) {
      out << image_path << ": " << s.message() << " (skipped)\n";
      continue;
    }
    BoardObservation o;
    const Eigen::Vector3d rvec(pose.board_rotation_rad[0], pose.board_rotation_rad[1],
                               pose.board_rotation_rad[2]);
    o.camera_from_board_rotation =
        rvec.norm() > 0 ? Eigen::AngleAxisd(rvec.norm(), rvec.normalized()).toRotationMatrix()
                        : Eigen::Matrix3d::Identity();
    o.camera_from_board_translation_m = Eigen::Vector3d(
        pose.board_translation_m[0], pose.board_translation_m[1], pose.board_translation_m[2]);
    auto a = scan->Column("angle_rad");
    auto r = scan->Column("range_m");
    if (!a.ok() || !r.ok()) {
      err << "autopilot: " << scan_path << ": " << (a.ok() ? r : a).status().message()
          << " (skipped)\n";
      continue;
    }
    for (const auto& row : scan->rows) {
      o.scan.push_back({row[static_cast<size_t>(*a)], row[static_cast<size_t>(*r)]});
    }
    observations.push_back(std::move(o));
  }
  auto result = calibrator->Calibrate(observations);
  if (!result.ok()) return Fail(result.status(), err, 1);
  const Eigen::Isometry3d& t = result->camera_from_lidar;
  const Eigen::AngleAxisd aa(t.linear());
  out << "camera_from_lidar: translation (" << Fmt(t.translation().x(), 4) << ", "
      << Fmt(t.translation().y(), 4) << ", " << Fmt(t.translation().z(), 4) << ") m, rotation "
      << Fmt(aa.angle() * 180.0 / M_PI, 3) << " deg; " << result->num_poses_used << " poses, "
      << result->num_points << " points, rms " << Fmt(1000.0 * result->rms_plane_distance_m, 1)
      << " mm; 1-sigma t (" << Fmt(1000.0 * std::sqrt(result->covariance(3, 3)), 1) << ", "
      << Fmt(1000.0 * std::sqrt(result->covariance(4, 4)), 1) << ", "
      << Fmt(1000.0 * std::sqrt(result->covariance(5, 5)), 1) << ") mm\n";
  return WriteBlock(
      CameraLidarBlock(
          t, "autopilot calibrate camera-lidar: " + std::to_string(result->num_poses_used) +
                 " poses, rms " + Fmt(1000.0 * result->rms_plane_distance_m, 1) + " mm"),
      args.out_path, out, err);
}

int RunImuCalibration(const ImuToolArgs& args, std::ostream& out, std::ostream& err) {
  auto table = ReadCsv(args.csv_path);
  if (!table.ok()) return Fail(table.status(), err, 2);
  auto time_col = ColumnIndex(*table, args.time_column);
  if (!time_col.ok()) return Fail(time_col.status(), err, 2);
  std::array<size_t, 3> gyro{};
  std::array<size_t, 3> accel{};
  for (size_t k = 0; k < 3; ++k) {
    auto g = ColumnIndex(*table, args.gyro_columns[k]);
    auto a = ColumnIndex(*table, args.accel_columns[k]);
    if (!g.ok()) return Fail(g.status(), err, 2);
    if (!a.ok()) return Fail(a.status(), err, 2);
    gyro[k] = *g;
    accel[k] = *a;
  }
  std::vector<ImuSample> samples;
  for (const auto& row : table->rows) {
    ImuSample s;
    s.time_s = row[*time_col] * args.time_scale_s;
    for (size_t k = 0; k < 3; ++k) {
      s.gyro_radps(static_cast<Eigen::Index>(k)) = row[gyro[k]] * args.gyro_scale_radps;
      s.accel_mps2(static_cast<Eigen::Index>(k)) = row[accel[k]] * args.accel_scale_mps2;
    }
    samples.push_back(s);
  }
  out << samples.size() << " samples (" << table->skipped_lines << " malformed lines skipped)\n";
  StillnessOptions still;
  still.window_s = args.window_s;
  still.max_gyro_std_radps = args.max_gyro_std_radps;
  auto bias = EstimateGyroBias(samples, still);
  std::optional<Eigen::Vector3d> gyro_bias;
  if (bias.ok()) {
    gyro_bias = bias->bias_radps;
    out << "gyro bias (" << Fmt(bias->bias_radps.x(), 5) << ", " << Fmt(bias->bias_radps.y(), 5)
        << ", " << Fmt(bias->bias_radps.z(), 5) << ") rad/s over " << Fmt(bias->interval.start_s, 2)
        << "-" << Fmt(bias->interval.end_s, 2) << " s\n";
  } else {
    out << "gyro bias: " << bias.status().message() << "\n";
  }
  std::optional<AccelCorrection> accel_correction;
  const auto positions = PositionMeans(FindStillWindows(samples, still), 1.0);
  AccelCalibrator::Options accel_options;
  accel_options.model = args.misalignment ? AccelCalibrator::Model::kMisalignment
                                          : AccelCalibrator::Model::kBiasScale;
  auto accel_calibrator = AccelCalibrator::Create(accel_options);
  auto fit = accel_calibrator->Fit(positions);
  if (fit.ok()) {
    accel_correction = AccelCorrection{fit->bias_mps2, fit->transform};
    out << "accelerometer: " << fit->num_positions << " positions, bias ("
        << Fmt(fit->bias_mps2.x(), 4) << ", " << Fmt(fit->bias_mps2.y(), 4) << ", "
        << Fmt(fit->bias_mps2.z(), 4) << ") m/s^2, rms " << Fmt(fit->rms_residual_mps2, 4)
        << " (raw " << Fmt(fit->raw_rms_residual_mps2, 4) << ") m/s^2\n";
  } else {
    out << "accelerometer (" << positions.size() << " still positions): " << fit.status().message()
        << "\n";
  }
  if (!gyro_bias && !accel_correction) {
    err << "autopilot: nothing calibrated\n";
    return 1;
  }
  return WriteBlock(
      ImuBlock(gyro_bias, accel_correction, "autopilot calibrate imu: " + args.csv_path),
      args.out_path, out, err);
}

int RunMagCalibration(const MagToolArgs& args, std::ostream& out, std::ostream& err) {
  auto table = ReadCsv(args.csv_path);
  if (!table.ok()) return Fail(table.status(), err, 2);
  std::array<size_t, 3> cols{};
  for (size_t k = 0; k < 3; ++k) {
    auto c = ColumnIndex(*table, args.columns[k]);
    if (!c.ok()) return Fail(c.status(), err, 2);
    cols[k] = *c;
  }
  std::vector<Eigen::Vector3d> samples;
  for (const auto& row : table->rows) {
    samples.emplace_back(row[cols[0]] * args.scale_ut, row[cols[1]] * args.scale_ut,
                         row[cols[2]] * args.scale_ut);
  }
  auto fitter = EllipsoidFitter::Create({});
  auto fit = fitter->Fit(samples);
  MagCorrection m;
  std::string how;
  if (fit.ok()) {
    m = {fit->hard_iron_ut, fit->soft_iron, fit->field_strength_ut};
    how = "hard and soft iron";
    out << "ellipsoid: norm std raw " << Fmt(fit->raw_norm_std_ut, 3) << ", hard iron only "
        << Fmt(fit->sphere_norm_std_ut, 3) << ", corrected " << Fmt(fit->corrected_norm_std_ut, 3)
        << " uT\n";
  } else if (fit.status().code() == core::StatusCode::kFailedPrecondition) {
    // The sphere is determined where the ellipsoid is not: keep the hard iron.
    out << "ellipsoid rejected: " << fit.status().message() << "\nfalling back to the sphere "
        << "(hard iron only, soft iron = identity)\n";
    SphereFitter::Options so;
    so.loss = SphereFitter::Loss::kHuber;
    so.inlier_threshold_ut = 1000.0;
    auto sphere = SphereFitter::Create(so)->Fit(samples);
    if (!sphere.ok()) return Fail(sphere.status(), err, 1);
    m = {sphere->centre_ut, Eigen::Matrix3d::Identity(), sphere->radius_ut};
    how = "hard iron only";
  } else {
    return Fail(fit.status(), err, 1);
  }
  out << "hard iron (" << Fmt(m.hard_iron_ut.x(), 2) << ", " << Fmt(m.hard_iron_ut.y(), 2) << ", "
      << Fmt(m.hard_iron_ut.z(), 2) << ") uT, field " << Fmt(m.field_strength_ut, 2) << " uT\n";
  return WriteBlock(MagnetometerBlock(m, "autopilot calibrate mag (" + how + "): " + args.csv_path),
                    args.out_path, out, err);
}

}  // namespace autopilot::calibration
