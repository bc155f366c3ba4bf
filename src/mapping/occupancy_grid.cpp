#include "autopilot/mapping/occupancy_grid.hpp"

#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

namespace autopilot::mapping {
namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

double Probability(float log_odds) { return 1.0 - 1.0 / (1.0 + std::exp(log_odds)); }

}  // namespace

core::Status OccupancyGrid::Options::Validate() const {
  auto bad = [](const char* name, double v, const char* range) {
    return core::InvalidArgumentError(std::string(name) + " must be in " + range + ", got " +
                                      std::to_string(v));
  };
  if (!InRange(resolution_m, 0.005, 10.0)) return bad("resolution_m", resolution_m, "[0.005, 10]");
  if (!InRange(hit_log_odds, 1e-9, 10.0)) return bad("hit_log_odds", hit_log_odds, "(0, 10]");
  if (!InRange(miss_log_odds, -10.0, -1e-9)) {
    return bad("miss_log_odds", miss_log_odds, "[-10, 0)");
  }
  if (!InRange(clamp_log_odds, 1e-9, 50.0)) {
    return bad("clamp_log_odds", clamp_log_odds, "(0, 50]");
  }
  if (!InRange(free_thresh, 1e-9, 1.0) || !InRange(occupied_thresh, 1e-9, 1.0 - 1e-9) ||
      !(free_thresh < occupied_thresh)) {
    return core::InvalidArgumentError("need 0 < free_thresh < occupied_thresh < 1");
  }
  if (!InRange(max_range_m, 1e-9, 1000.0)) return bad("max_range_m", max_range_m, "(0, 1000]");
  if (!InRange(margin_m, 0.0, 100.0)) return bad("margin_m", margin_m, "[0, 100]");
  if (max_cells < 1) return core::InvalidArgumentError("max_cells must be positive");
  return core::Status::Ok();
}

core::StatusOr<OccupancyGrid> OccupancyGrid::Build(
    const std::vector<Eigen::Vector3d>& poses,
    const std::vector<std::vector<Eigen::Vector2d>>& scans, const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  if (poses.size() != scans.size()) {
    return core::InvalidArgumentError("poses and scans differ in number");
  }
  // World endpoints, cut at the range limit, with whether each marks a hit.
  struct Beam {
    Eigen::Vector2d from, to;
    bool hit;
  };
  std::vector<Beam> beams;
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& p = poses[i];
    if (!p.allFinite()) continue;
    const double c = std::cos(p.z()), s = std::sin(p.z());
    const Eigen::Vector2d o(p.x(), p.y());
    lo = lo.cwiseMin(o);
    hi = hi.cwiseMax(o);
    for (const Eigen::Vector2d& q : scans[i]) {
      if (!q.allFinite()) continue;
      const double r = q.norm();
      if (!(r > 0.0)) continue;
      const bool hit = r <= options.max_range_m;
      const Eigen::Vector2d local = hit ? q : q * (options.max_range_m / r);
      const Eigen::Vector2d w = o + Eigen::Vector2d(c * local.x() - s * local.y(),
                                                     s * local.x() + c * local.y());
      beams.push_back({o, w, hit});
      lo = lo.cwiseMin(w);
      hi = hi.cwiseMax(w);
    }
  }
  if (beams.empty()) return core::InvalidArgumentError("no usable beams to build a grid from");
  OccupancyGrid g;
  g.options_ = options;
  const double res = options.resolution_m;
  g.origin_ = lo - Eigen::Vector2d::Constant(options.margin_m);
  const Eigen::Vector2d extent = hi - lo + Eigen::Vector2d::Constant(2.0 * options.margin_m);
  const double cells = std::ceil(extent.x() / res) * std::ceil(extent.y() / res);
  if (!(cells <= static_cast<double>(options.max_cells))) {
    return core::InvalidArgumentError("the grid would have " + std::to_string(cells) +
                                      " cells, over max_cells");
  }
  g.width_ = std::max(1, static_cast<int>(std::ceil(extent.x() / res)));
  g.height_ = std::max(1, static_cast<int>(std::ceil(extent.y() / res)));
  const size_t n = static_cast<size_t>(g.width_) * static_cast<size_t>(g.height_);
  g.log_odds_.assign(n, 0.0f);
  g.seen_.assign(n, 0);
  const auto clamp = static_cast<float>(options.clamp_log_odds);
  auto update = [&](int ix, int iy, double delta) {
    if (ix < 0 || iy < 0 || ix >= g.width_ || iy >= g.height_) return;
    const size_t k = static_cast<size_t>(iy) * static_cast<size_t>(g.width_) +
                     static_cast<size_t>(ix);
    g.log_odds_[k] = std::clamp(g.log_odds_[k] + static_cast<float>(delta), -clamp, clamp);
    g.seen_[k] = 1;
  };
  for (const Beam& b : beams) {
    // Cells along the beam by a DDA walk (Amanatides and Woo), the end cell excluded.
    const Eigen::Vector2d a = (b.from - g.origin_) / res;
    const Eigen::Vector2d e = (b.to - g.origin_) / res;
    int ix = static_cast<int>(std::floor(a.x())), iy = static_cast<int>(std::floor(a.y()));
    const int ex = static_cast<int>(std::floor(e.x())), ey = static_cast<int>(std::floor(e.y()));
    const Eigen::Vector2d d = e - a;
    const int sx = d.x() > 0 ? 1 : -1, sy = d.y() > 0 ? 1 : -1;
    const double inf = std::numeric_limits<double>::infinity();
    const double tdx = d.x() != 0.0 ? std::abs(1.0 / d.x()) : inf;
    const double tdy = d.y() != 0.0 ? std::abs(1.0 / d.y()) : inf;
    // Parameter (0 at the sensor, 1 at the end) of the first cell boundary in x and in y.
    auto first = [inf](double v, int step, double dt) {
      if (!std::isfinite(dt)) return inf;
      const double cell = std::floor(v);
      return (step > 0 ? cell + 1.0 - v : v - cell) * dt;
    };
    double tx = first(a.x(), sx, tdx);
    double ty = first(a.y(), sy, tdy);
    for (int guard = 0; (ix != ex || iy != ey) && guard < 4 * (g.width_ + g.height_); ++guard) {
      update(ix, iy, options.miss_log_odds);
      if (tx < ty) {
        tx += tdx;
        ix += sx;
      } else {
        ty += tdy;
        iy += sy;
      }
    }
    update(ex, ey, b.hit ? options.hit_log_odds : options.miss_log_odds);
  }
  return g;
}

OccupancyGrid::Cell OccupancyGrid::At(int ix, int iy) const {
  if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) return Cell::kUnknown;
  const size_t k = static_cast<size_t>(iy) * static_cast<size_t>(width_) + static_cast<size_t>(ix);
  if (!seen_[k]) return Cell::kUnknown;
  const double p = Probability(log_odds_[k]);
  if (p > options_.occupied_thresh) return Cell::kOccupied;
  if (p < options_.free_thresh) return Cell::kFree;
  return Cell::kUnknown;
}

std::vector<Eigen::Vector2d> OccupancyGrid::OccupiedCentres() const {
  std::vector<Eigen::Vector2d> out;
  for (int iy = 0; iy < height_; ++iy) {
    for (int ix = 0; ix < width_; ++ix) {
      if (At(ix, iy) != Cell::kOccupied) continue;
      out.push_back(origin_ + options_.resolution_m * Eigen::Vector2d(ix + 0.5, iy + 0.5));
    }
  }
  return out;
}

std::vector<std::uint8_t> OccupancyGrid::CellClasses() const {
  std::vector<std::uint8_t> out;
  out.reserve(log_odds_.size());
  for (int iy = 0; iy < height_; ++iy) {
    for (int ix = 0; ix < width_; ++ix) out.push_back(static_cast<std::uint8_t>(At(ix, iy)));
  }
  return out;
}

core::Status OccupancyGrid::Write(const std::string& dir, const std::string& name) const {
  cv::Mat image(height_, width_, CV_8UC1);
  for (int row = 0; row < height_; ++row) {
    const int iy = height_ - 1 - row;  // The first row is the top.
    for (int ix = 0; ix < width_; ++ix) {
      const Cell c = At(ix, iy);
      image.at<std::uint8_t>(row, ix) = c == Cell::kOccupied ? 0 : c == Cell::kFree ? 254 : 205;
    }
  }
  const std::string pgm = dir + "/" + name + ".pgm";
  bool written = false;
  try {
    written = cv::imwrite(pgm, image);
  } catch (const cv::Exception& e) {
    return core::InternalError("cannot write " + pgm + ": " + e.what());
  }
  if (!written) return core::InternalError("cannot write " + pgm);
  const std::string yaml = dir + "/" + name + ".yaml";
  std::ofstream out(yaml);
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "image: %s.pgm\nmode: trinary\nresolution: %.6f\norigin: [%.6f, %.6f, 0.0]\n"
                "negate: 0\noccupied_thresh: %.3f\nfree_thresh: %.3f\n",
                name.c_str(), options_.resolution_m, origin_.x(), origin_.y(),
                options_.occupied_thresh, options_.free_thresh);
  out << buf;
  if (!out) return core::InternalError("cannot write " + yaml);
  return core::Status::Ok();
}

core::StatusOr<OccupancyGrid> OccupancyGrid::Read(const std::string& yaml_path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(yaml_path, ec)) {
    return core::NotFoundError("map " + yaml_path + ": no such file");
  }
  const auto bad = [&](const std::string& what) {
    return core::InvalidArgumentError("map " + yaml_path + ": " + what);
  };
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(yaml_path);
  } catch (const YAML::Exception& e) {
    return bad(std::string("not YAML: ") + e.what());
  }
  if (!doc.IsMap()) return bad("not a map_server YAML (no keys)");
  std::string image_name, mode = "trinary";
  double resolution = 0.0, occupied = 0.65, free = 0.196;
  std::vector<double> origin;
  int negate = 0;
  try {
    if (!doc["image"] || !doc["resolution"] || !doc["origin"]) {
      return bad("needs image, resolution and origin");
    }
    image_name = doc["image"].as<std::string>();
    resolution = doc["resolution"].as<double>();
    origin = doc["origin"].as<std::vector<double>>();
    if (doc["negate"]) negate = doc["negate"].as<int>();
    if (doc["occupied_thresh"]) occupied = doc["occupied_thresh"].as<double>();
    if (doc["free_thresh"]) free = doc["free_thresh"].as<double>();
    if (doc["mode"]) mode = doc["mode"].as<std::string>();
  } catch (const YAML::Exception& e) {
    return bad(std::string("a key of the wrong type: ") + e.what());
  }
  if (origin.size() != 3 || !std::isfinite(origin[0]) || !std::isfinite(origin[1])) {
    return bad("origin must be [x, y, yaw]");
  }
  if (origin[2] != 0.0) return bad("origin yaw must be 0 (a rotated map is not supported)");
  if (negate != 0 && negate != 1) return bad("negate must be 0 or 1");
  if (mode != "trinary" && mode != "scale") {
    return bad("mode must be trinary or scale, got " + mode);
  }
  OccupancyGrid g;
  g.options_.resolution_m = resolution;
  g.options_.occupied_thresh = occupied;
  g.options_.free_thresh = free;
  if (const core::Status st = g.options_.Validate(); !st.ok()) return bad(st.message());
  std::filesystem::path image_path(image_name);
  if (image_path.is_relative()) {
    image_path = std::filesystem::path(yaml_path).parent_path() / image_path;
  }
  cv::Mat image;
  try {
    image = cv::imread(image_path.string(), cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return bad("cannot read its image " + image_path.string() + ": " + e.what());
  }
  if (image.empty()) return bad("cannot read its image " + image_path.string());
  if (static_cast<double>(image.rows) * image.cols > static_cast<double>(g.options_.max_cells)) {
    return bad("its image has over max_cells cells");
  }
  g.width_ = image.cols;
  g.height_ = image.rows;
  g.origin_ = Eigen::Vector2d(origin[0], origin[1]);
  const std::size_t n = static_cast<std::size_t>(g.width_) * static_cast<std::size_t>(g.height_);
  g.log_odds_.assign(n, 0.0f);
  g.seen_.assign(n, 0);
  // Far beyond any threshold in (0, 1 - 1e-9): At() gives back the class read.
  constexpr float kSure = 30.0f;
  for (int row = 0; row < g.height_; ++row) {
    const int iy = g.height_ - 1 - row;  // The first row is the top.
    for (int ix = 0; ix < g.width_; ++ix) {
      const double v = image.at<std::uint8_t>(row, ix);
      const double p = negate ? v / 255.0 : (255.0 - v) / 255.0;
      const std::size_t k =
          static_cast<std::size_t>(iy) * static_cast<std::size_t>(g.width_) + static_cast<std::size_t>(ix);
      if (p > occupied) {
        g.log_odds_[k] = kSure;
        g.seen_[k] = 1;
      } else if (p < free) {
        g.log_odds_[k] = -kSure;
        g.seen_[k] = 1;
      }
    }
  }
  return g;
}

core::StatusOr<OccupancyGrid> WriteMapFolder(
    const std::string& dir, const std::vector<double>& times_s,
    const std::vector<Eigen::Vector3d>& poses,
    const std::vector<std::vector<Eigen::Vector2d>>& scans, const OccupancyGrid::Options& options) {
  if (times_s.size() != poses.size()) {
    return core::InvalidArgumentError("times and poses differ in number");
  }
  auto grid = OccupancyGrid::Build(poses, scans, options);
  if (!grid.ok()) return grid.status();
  AUTOPILOT_RETURN_IF_ERROR(grid->Write(dir));
  const std::string path = dir + "/trajectory.txt";
  std::ofstream traj(path);
  char line[200];
  for (std::size_t i = 0; i < poses.size() && traj; ++i) {
    std::snprintf(line, sizeof line, "%.6f %.6f %.6f %.7f\n", times_s[i], poses[i].x(),
                  poses[i].y(), poses[i].z());
    traj << line;
  }
  if (!traj) return core::InternalError("cannot write " + path);
  return grid;
}

}  // namespace autopilot::mapping
