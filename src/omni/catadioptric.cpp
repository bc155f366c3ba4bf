#include "autopilot/omni/catadioptric.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

namespace autopilot::omni {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kConstraintSamples = 1024;  // mirror points checked against the constraints
constexpr double kTableStepPx = 0.25;     // h(rho) table spacing
constexpr int kBisections = 48;

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

std::string Fmt(double v, int decimals = 4) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

double RimOf(const MirrorProfile& m) {
  return m.type == MirrorType::kSampled && !m.sample_x_m.empty() ? m.sample_x_m.back()
                                                                 : m.rim_radius_m;
}

cv::Mat View(const Image& image) {
  // OpenCV only reads through this header.
  return cv::Mat(image.height_px, image.width_px, CV_8UC(image.channels),
                 const_cast<std::uint8_t*>(image.pixels.data()));
}

}  // namespace

core::StatusOr<MirrorType> ParseMirrorType(const std::string& name) {
  if (name == "cone") return MirrorType::kCone;
  if (name == "sphere") return MirrorType::kSphere;
  if (name == "paraboloid") return MirrorType::kParaboloid;
  if (name == "sampled") return MirrorType::kSampled;
  return core::InvalidArgumentError("unknown mirror type '" + name +
                                    "' (cone, sphere, paraboloid, sampled)");
}

const char* MirrorTypeName(MirrorType type) {
  switch (type) {
    case MirrorType::kCone:
      return "cone";
    case MirrorType::kSphere:
      return "sphere";
    case MirrorType::kParaboloid:
      return "paraboloid";
    case MirrorType::kSampled:
      return "sampled";
  }
  return "?";
}

bool Image::Valid() const {
  return width_px > 0 && height_px > 0 && (channels == 1 || channels == 3) &&
         pixels.size() == static_cast<size_t>(width_px) * static_cast<size_t>(height_px) *
                              static_cast<size_t>(channels);
}

core::Status CatadioptricOptions::Validate() const {
  const MirrorProfile& m = mirror;
  if (m.type == MirrorType::kSampled) {
    const auto& xs = m.sample_x_m;
    const auto& zs = m.sample_z_m;
    if (xs.size() != zs.size() || xs.size() < 4) {
      return core::InvalidArgumentError(
          "sampled mirror needs at least 4 (x, z) samples of equal "
          "count, got " +
          std::to_string(xs.size()) + " x and " + std::to_string(zs.size()) + " z");
    }
    if (!(std::abs(xs.front()) < 1e-12)) {
      return core::InvalidArgumentError(
          "sampled mirror: the first sample must be on the axis "
          "(x = 0), got x = " +
          Fmt(xs.front()));
    }
    for (size_t i = 0; i < xs.size(); ++i) {
      if (!std::isfinite(xs[i]) || !std::isfinite(zs[i])) {
        return core::InvalidArgumentError("sampled mirror: sample " + std::to_string(i) +
                                          " is not finite");
      }
      if (i > 0 && !(xs[i] > xs[i - 1])) {
        return core::InvalidArgumentError("sampled mirror: x must increase strictly, sample " +
                                          std::to_string(i) + " does not");
      }
    }
    if (!InRange(xs.back(), 1e-6, 1.0)) {
      return core::InvalidArgumentError("sampled mirror: rim radius (last x) must be in (0, 1] m");
    }
  } else if (!InRange(m.rim_radius_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("rim_radius_m must be in (0, 1], got " + Fmt(m.rim_radius_m));
  }
  if (m.type == MirrorType::kCone && !InRange(m.cone_height_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("cone_height_m must be in (0, 1], got " +
                                      Fmt(m.cone_height_m));
  }
  if (m.type == MirrorType::kSphere &&
      !(InRange(m.sphere_radius_m, 0.0, 10.0) && m.sphere_radius_m > m.rim_radius_m)) {
    return core::InvalidArgumentError("sphere_radius_m must be in (rim_radius_m, 10], got " +
                                      Fmt(m.sphere_radius_m) + " with rim " + Fmt(m.rim_radius_m));
  }
  if (m.type == MirrorType::kParaboloid && !InRange(m.paraboloid_height_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("paraboloid_height_m must be in (0, 1], got " +
                                      Fmt(m.paraboloid_height_m));
  }
  if (!InRange(focus_height_m, 1e-6, 10.0)) {
    return core::InvalidArgumentError("focus_height_m must be in (0, 10], got " +
                                      Fmt(focus_height_m));
  }
  if (!InRange(focal_length_px, 1e-6, 1e5)) {
    return core::InvalidArgumentError("focal_length_px must be in (0, 1e5], got " +
                                      Fmt(focal_length_px));
  }
  if (image_width_px < 16 || image_width_px > 20000 || image_height_px < 16 ||
      image_height_px > 20000) {
    return core::InvalidArgumentError("image size must be in [16, 20000] px, got " +
                                      std::to_string(image_width_px) + " x " +
                                      std::to_string(image_height_px));
  }
  if (!InRange(centre_x_px, 0.0, image_width_px - 1.0) ||
      !InRange(centre_y_px, 0.0, image_height_px - 1.0)) {
    return core::InvalidArgumentError("image centre (" + Fmt(centre_x_px, 1) + ", " +
                                      Fmt(centre_y_px, 1) + ") px is outside the image");
  }
  if (!InRange(inner_radius_px, 0.0, 1e5)) {
    return core::InvalidArgumentError("inner_radius_px must be >= 0, got " + Fmt(inner_radius_px));
  }
  if (!(InRange(cylinder_radius_m, 0.0, 1000.0) && cylinder_radius_m > RimOf(m))) {
    return core::InvalidArgumentError("cylinder_radius_m must be in (rim radius, 1000], got " +
                                      Fmt(cylinder_radius_m));
  }
  if (panorama_width_px < 16 || panorama_width_px > 20000) {
    return core::InvalidArgumentError("panorama_width_px must be in [16, 20000], got " +
                                      std::to_string(panorama_width_px));
  }
  if (panorama_height_px < 0 || panorama_height_px > 20000 ||
      (panorama_height_px > 0 && panorama_height_px < 2)) {
    return core::InvalidArgumentError("panorama_height_px must be 0 (auto) or in [2, 20000], got " +
                                      std::to_string(panorama_height_px));
  }
  return core::Status::Ok();
}

CatadioptricModel::CatadioptricModel(const CatadioptricOptions& options) : options_(options) {
  const MirrorProfile& m = options_.mirror;
  if (m.type == MirrorType::kSampled) {
    // Fritsch-Carlson tangents: secants averaged harmonically, zero at a change of sign, so the
    // interpolant keeps the samples' monotonicity.
    const auto& xs = m.sample_x_m;
    const auto& zs = m.sample_z_m;
    const size_t n = xs.size();
    std::vector<double> d(n - 1);
    for (size_t k = 0; k + 1 < n; ++k) d[k] = (zs[k + 1] - zs[k]) / (xs[k + 1] - xs[k]);
    slopes_.assign(n, 0.0);
    // End tangents by the one-sided three-point formula, kept to the secant's sign and within
    // three times it (the shape-preserving end rule of Fritsch-Carlson interpolation).
    const auto end_slope = [](double h0, double h1, double d0, double d1) {
      double t = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
      if (t * d0 <= 0.0) {
        t = 0.0;
      } else if (d0 * d1 <= 0.0 && std::abs(t) > 3.0 * std::abs(d0)) {
        t = 3.0 * d0;
      }
      return t;
    };
    slopes_[0] = end_slope(xs[1] - xs[0], xs[2] - xs[1], d[0], d[1]);
    slopes_[n - 1] = end_slope(xs[n - 1] - xs[n - 2], xs[n - 2] - xs[n - 3], d[n - 2], d[n - 3]);
    for (size_t k = 1; k + 1 < n; ++k) {
      if (d[k - 1] * d[k] > 0.0) {
        const double w1 = 2.0 * (xs[k + 1] - xs[k]) + (xs[k] - xs[k - 1]);
        const double w2 = (xs[k + 1] - xs[k]) + 2.0 * (xs[k] - xs[k - 1]);
        slopes_[k] = (w1 + w2) / (w1 / d[k - 1] + w2 / d[k]);
      }
    }
  }
}

double CatadioptricModel::MirrorHeight(double x_m) const {
  const MirrorProfile& m = options_.mirror;
  const double rim = RimOf(m);
  const double x = std::clamp(x_m, 0.0, rim);
  switch (m.type) {
    case MirrorType::kCone:
      return m.cone_height_m * (1.0 - x / rim);
    case MirrorType::kSphere: {
      const double r2 = m.sphere_radius_m * m.sphere_radius_m;
      return std::sqrt(r2 - x * x) - std::sqrt(r2 - rim * rim);
    }
    case MirrorType::kParaboloid:
      return m.paraboloid_height_m * (1.0 - (x / rim) * (x / rim));
    case MirrorType::kSampled: {
      const auto& xs = m.sample_x_m;
      const auto& zs = m.sample_z_m;
      size_t k = static_cast<size_t>(std::upper_bound(xs.begin(), xs.end(), x) - xs.begin());
      k = std::clamp<size_t>(k, 1, xs.size() - 1) - 1;
      const double hk = xs[k + 1] - xs[k];
      const double t = (x - xs[k]) / hk;
      const double t2 = t * t;
      const double t3 = t2 * t;
      return (2 * t3 - 3 * t2 + 1) * zs[k] + (t3 - 2 * t2 + t) * hk * slopes_[k] +
             (-2 * t3 + 3 * t2) * zs[k + 1] + (t3 - t2) * hk * slopes_[k + 1];
    }
  }
  return 0.0;
}

double CatadioptricModel::MirrorSlope(double x_m) const {
  const MirrorProfile& m = options_.mirror;
  const double rim = RimOf(m);
  const double x = std::clamp(x_m, 0.0, rim);
  switch (m.type) {
    case MirrorType::kCone:
      return -m.cone_height_m / rim;
    case MirrorType::kSphere:
      return -x / std::sqrt(m.sphere_radius_m * m.sphere_radius_m - x * x);
    case MirrorType::kParaboloid:
      return -2.0 * m.paraboloid_height_m * x / (rim * rim);
    case MirrorType::kSampled: {
      const auto& xs = m.sample_x_m;
      const auto& zs = m.sample_z_m;
      size_t k = static_cast<size_t>(std::upper_bound(xs.begin(), xs.end(), x) - xs.begin());
      k = std::clamp<size_t>(k, 1, xs.size() - 1) - 1;
      const double hk = xs[k + 1] - xs[k];
      const double t = (x - xs[k]) / hk;
      const double t2 = t * t;
      return ((6 * t2 - 6 * t) * zs[k] + (-6 * t2 + 6 * t) * zs[k + 1]) / hk +
             (3 * t2 - 4 * t + 1) * slopes_[k] + (3 * t2 - 2 * t) * slopes_[k + 1];
    }
  }
  return 0.0;
}

MirrorRay CatadioptricModel::TraceRadius(double image_radius_px) const {
  MirrorRay ray;
  const double rim = RimOf(options_.mirror);
  const double h_focus = options_.focus_height_m;
  ray.ray_angle_rad = std::atan(image_radius_px / options_.focal_length_px);
  const double tan_phi = image_radius_px / options_.focal_length_px;
  if (!(image_radius_px >= 0.0) || tan_phi > rim / (h_focus - MirrorHeight(rim)) * (1 + 1e-12)) {
    return ray;  // misses the mirror
  }
  // x = (H - f(x)) tan(phi): x / (H - f(x)) grows with x (a checked constraint), so bisect.
  double lo = 0.0;
  double hi = rim;
  for (int i = 0; i < kBisections; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid < (h_focus - MirrorHeight(mid)) * tan_phi) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const double x = 0.5 * (lo + hi);
  ray.mirror_x_m = x;
  ray.mirror_z_m = MirrorHeight(x);
  ray.surface_tilt_rad = std::atan(-MirrorSlope(x));
  // Law of reflection about the tangent (tilted down by alpha): theta = pi/2 - phi - 2 alpha.
  ray.elevation_rad = 0.5 * kPi - ray.ray_angle_rad - 2.0 * ray.surface_tilt_rad;
  ray.cylinder_height_m =
      ray.mirror_z_m + (options_.cylinder_radius_m - x) * std::tan(ray.elevation_rad);
  ray.valid = std::abs(ray.elevation_rad) < 0.5 * kPi &&
              image_radius_px >= inner_radius_px_ - 1e-9 &&
              image_radius_px <= rim_radius_px_ + 1e-9;
  return ray;
}

core::Status CatadioptricModel::CheckConstraints() const {
  const double rim = RimOf(options_.mirror);
  const double h_focus = options_.focus_height_m;
  // One pass per constraint, so the reason names the first one broken anywhere on the mirror.
  const auto at = [](double x) { return " at x = " + Fmt(1000.0 * x, 2) + " mm"; };
  std::vector<double> xs;
  for (int i = 0; i <= kConstraintSamples; ++i) xs.push_back(rim * i / kConstraintSamples);
  for (double x : xs) {
    const double f = MirrorHeight(x);
    if (!(f < h_focus)) {
      return core::InvalidArgumentError("mirror reaches the focus: f(x) = " + Fmt(f) +
                                        " m >= focus height " + Fmt(h_focus) + " m" + at(x));
    }
  }
  for (double x : xs) {
    const double s = MirrorSlope(x);
    if (s > 1e-9) {
      return core::InvalidArgumentError(
          "mirror profile is not monotonic: it rises outwards (f'(x) = " + Fmt(s) + " > 0)" +
          at(x));
    }
  }
  double last_slope = MirrorSlope(0.0);
  for (double x : xs) {
    const double s = MirrorSlope(x);
    if (s > last_slope + 1e-6) {
      return core::InvalidArgumentError(
          "mirror profile is not convex up: its slope flattens outwards (f'' > 0)" + at(x));
    }
    last_slope = std::min(last_slope, s);
  }
  for (double x : xs) {
    const double f = MirrorHeight(x);
    const double s = MirrorSlope(x);
    if (!(f - x * s < h_focus)) {
      return core::InvalidArgumentError(
          "mapping is not unique: the camera ray grazes the mirror (its tangent meets the axis "
          "above the focus, f - x f' = " +
          Fmt(f - x * s) + " m >= H)" + at(x));
    }
  }
  // Over the used image radii: theta and h strictly decreasing, every ray leaving outwards.
  double last_theta = 0.0;
  double last_h = 0.0;
  for (size_t i = 0; i < table_radius_px_.size(); ++i) {
    const MirrorRay ray = TraceRadius(table_radius_px_[i]);
    const std::string where = " at image radius " + Fmt(table_radius_px_[i], 1) + " px";
    if (!(std::abs(ray.elevation_rad) < 0.5 * kPi)) {
      return core::InvalidArgumentError("reflected ray does not leave outwards (elevation " +
                                        Fmt(ray.elevation_rad * 180.0 / kPi, 1) + " deg)" + where);
    }
    if (i > 0 && !(ray.elevation_rad < last_theta)) {
      return core::InvalidArgumentError(
          "mapping is not unique: the elevation does not fall with the image radius" + where);
    }
    if (i > 0 && !(ray.cylinder_height_m < last_h)) {
      return core::InvalidArgumentError(
          "mapping is not unique: the cylinder height does not fall with the image radius" + where);
    }
    last_theta = ray.elevation_rad;
    last_h = ray.cylinder_height_m;
  }
  return core::Status::Ok();
}

core::StatusOr<CatadioptricModel> CatadioptricModel::Create(const CatadioptricOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  CatadioptricModel model(options);
  const double rim = RimOf(options.mirror);
  const double rim_height = model.MirrorHeight(rim);
  if (!(rim_height < options.focus_height_m)) {
    return core::InvalidArgumentError("mirror rim is not below the focus");
  }
  model.rim_radius_px_ = options.focal_length_px * rim / (options.focus_height_m - rim_height);
  model.inner_radius_px_ =
      options.inner_radius_px > 0.0 ? options.inner_radius_px : 0.1 * model.rim_radius_px_;
  if (!(model.inner_radius_px_ < model.rim_radius_px_ - 2.0)) {
    return core::InvalidArgumentError("inner_radius_px " + Fmt(model.inner_radius_px_, 1) +
                                      " must be below the rim's image radius " +
                                      Fmt(model.rim_radius_px_, 1) + " px minus 2");
  }
  const int steps =
      static_cast<int>(std::ceil((model.rim_radius_px_ - model.inner_radius_px_) / kTableStepPx));
  for (int i = 0; i <= steps; ++i) {
    const double rho =
        model.inner_radius_px_ + (model.rim_radius_px_ - model.inner_radius_px_) * i / steps;
    model.table_radius_px_.push_back(rho);
  }
  AUTOPILOT_RETURN_IF_ERROR(model.CheckConstraints());
  for (double rho : model.table_radius_px_) {
    model.table_height_m_.push_back(model.TraceRadius(rho).cylinder_height_m);
  }
  return model;
}

double CatadioptricModel::RadiusForHeight(double height_m) const {
  // table_height_m_ falls strictly; find the bracketing pair.
  const auto& hs = table_height_m_;
  if (height_m >= hs.front()) return table_radius_px_.front();
  if (height_m <= hs.back()) return table_radius_px_.back();
  const auto it = std::lower_bound(hs.begin(), hs.end(), height_m, std::greater<double>());
  const size_t k = static_cast<size_t>(it - hs.begin());
  const double a = (height_m - hs[k - 1]) / (hs[k] - hs[k - 1]);
  return table_radius_px_[k - 1] + a * (table_radius_px_[k] - table_radius_px_[k - 1]);
}

PanoramaReport CatadioptricModel::Report() const {
  PanoramaReport r;
  r.width_px = options_.panorama_width_px;
  r.height_px = options_.panorama_height_px > 0
                    ? options_.panorama_height_px
                    : std::max(2, static_cast<int>(std::lround(rim_radius_px_ - inner_radius_px_)));
  r.inner_radius_px = inner_radius_px_;
  r.rim_radius_px = rim_radius_px_;
  const MirrorRay top = TraceRadius(inner_radius_px_);
  const MirrorRay bottom = TraceRadius(rim_radius_px_);
  r.max_elevation_deg = top.elevation_rad * 180.0 / kPi;
  r.min_elevation_deg = bottom.elevation_rad * 180.0 / kPi;
  r.vertical_fov_deg = r.max_elevation_deg - r.min_elevation_deg;
  r.top_height_m = table_height_m_.front();
  r.bottom_height_m = table_height_m_.back();
  r.min_vertical_px_per_deg = 1e300;
  double last_theta_deg = r.max_elevation_deg;
  for (size_t i = 1; i < table_radius_px_.size(); ++i) {
    const double theta_deg = TraceRadius(table_radius_px_[i]).elevation_rad * 180.0 / kPi;
    const double density =
        (table_radius_px_[i] - table_radius_px_[i - 1]) / (last_theta_deg - theta_deg);
    r.min_vertical_px_per_deg = std::min(r.min_vertical_px_per_deg, density);
    r.max_vertical_px_per_deg = std::max(r.max_vertical_px_per_deg, density);
    last_theta_deg = theta_deg;
  }
  r.mean_vertical_px_per_deg = (rim_radius_px_ - inner_radius_px_) / r.vertical_fov_deg;
  r.inner_horizontal_px_per_deg = 2.0 * kPi * inner_radius_px_ / 360.0;
  r.rim_horizontal_px_per_deg = 2.0 * kPi * rim_radius_px_ / 360.0;
  r.panorama_px_per_deg_horizontal = r.width_px / 360.0;
  return r;
}

RemapTables CatadioptricModel::BuildRemap() const {
  const PanoramaReport report = Report();
  RemapTables t;
  t.width_px = report.width_px;
  t.height_px = report.height_px;
  const size_t n = static_cast<size_t>(t.width_px) * static_cast<size_t>(t.height_px);
  t.map_x_px.resize(n);
  t.map_y_px.resize(n);
  std::vector<double> cos_psi(static_cast<size_t>(t.width_px));
  std::vector<double> sin_psi(static_cast<size_t>(t.width_px));
  for (int c = 0; c < t.width_px; ++c) {
    const double psi = -2.0 * kPi * c / t.width_px;
    cos_psi[static_cast<size_t>(c)] = std::cos(psi);
    sin_psi[static_cast<size_t>(c)] = std::sin(psi);
  }
  for (int r = 0; r < t.height_px; ++r) {
    const double h = report.top_height_m +
                     (report.bottom_height_m - report.top_height_m) * r / (t.height_px - 1);
    t.row_height_m.push_back(h);
    const double rho = RadiusForHeight(h);
    for (int c = 0; c < t.width_px; ++c) {
      const size_t i =
          static_cast<size_t>(r) * static_cast<size_t>(t.width_px) + static_cast<size_t>(c);
      t.map_x_px[i] =
          static_cast<float>(options_.centre_x_px + rho * cos_psi[static_cast<size_t>(c)]);
      t.map_y_px[i] =
          static_cast<float>(options_.centre_y_px - rho * sin_psi[static_cast<size_t>(c)]);
    }
  }
  return t;
}

core::StatusOr<Image> CatadioptricModel::Unwarp(const Image& omni,
                                                const RemapTables& tables) const {
  if (!omni.Valid()) return core::InvalidArgumentError("omnidirectional image is invalid");
  if (omni.width_px != options_.image_width_px || omni.height_px != options_.image_height_px) {
    return core::InvalidArgumentError(
        "omnidirectional image is " + std::to_string(omni.width_px) + " x " +
        std::to_string(omni.height_px) + " px, the model expects " +
        std::to_string(options_.image_width_px) + " x " + std::to_string(options_.image_height_px));
  }
  const size_t n = static_cast<size_t>(tables.width_px) * static_cast<size_t>(tables.height_px);
  if (tables.width_px <= 0 || tables.height_px <= 0 || tables.map_x_px.size() != n ||
      tables.map_y_px.size() != n) {
    return core::InvalidArgumentError("remap tables are inconsistent");
  }
  const cv::Mat map_x(tables.height_px, tables.width_px, CV_32FC1,
                      const_cast<float*>(tables.map_x_px.data()));
  const cv::Mat map_y(tables.height_px, tables.width_px, CV_32FC1,
                      const_cast<float*>(tables.map_y_px.data()));
  Image out;
  out.width_px = tables.width_px;
  out.height_px = tables.height_px;
  out.channels = omni.channels;
  out.pixels.resize(n * static_cast<size_t>(omni.channels));
  cv::Mat dst(out.height_px, out.width_px, CV_8UC(out.channels), out.pixels.data());
  cv::remap(View(omni), dst, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
  return out;
}

core::StatusOr<Image> CatadioptricModel::Render(const Image& texture) const {
  if (!texture.Valid()) return core::InvalidArgumentError("texture image is invalid");
  const PanoramaReport report = Report();
  const int tw = texture.width_px;
  const int th = texture.height_px;
  const int ch = texture.channels;
  Image out;
  out.width_px = options_.image_width_px;
  out.height_px = options_.image_height_px;
  out.channels = ch;
  out.pixels.assign(static_cast<size_t>(out.width_px) * static_cast<size_t>(out.height_px) *
                        static_cast<size_t>(ch),
                    0);
  const auto texel = [&](int col, int row, int c) {
    col = ((col % tw) + tw) % tw;  // azimuth wraps
    row = std::clamp(row, 0, th - 1);
    return static_cast<double>(texture.pixels[(static_cast<size_t>(row) * static_cast<size_t>(tw) +
                                               static_cast<size_t>(col)) *
                                                  static_cast<size_t>(ch) +
                                              static_cast<size_t>(c)]);
  };
  const double height_span = report.bottom_height_m - report.top_height_m;
  std::vector<double> sum(static_cast<size_t>(ch));
  for (int v = 0; v < out.height_px; ++v) {
    for (int u = 0; u < out.width_px; ++u) {
      std::fill(sum.begin(), sum.end(), 0.0);
      for (int s = 0; s < 4; ++s) {
        const double dx = u + 0.25 + 0.5 * (s % 2) - 0.5 - options_.centre_x_px;
        const double dy = -(v + 0.25 + 0.5 * (s / 2) - 0.5 - options_.centre_y_px);
        const double rho = std::hypot(dx, dy);
        if (rho < inner_radius_px_ || rho > rim_radius_px_) continue;
        const MirrorRay ray = TraceRadius(rho);
        if (!ray.valid) continue;
        const double psi = std::atan2(dy, dx);
        double col = -psi / (2.0 * kPi) * tw;
        col -= tw * std::floor(col / tw);
        const double row = (ray.cylinder_height_m - report.top_height_m) / height_span * (th - 1);
        const int c0 = static_cast<int>(std::floor(col));
        const int r0 = static_cast<int>(std::floor(row));
        const double a = col - c0;
        const double b = row - r0;
        for (int c = 0; c < ch; ++c) {
          sum[static_cast<size_t>(c)] +=
              (1 - a) * (1 - b) * texel(c0, r0, c) + a * (1 - b) * texel(c0 + 1, r0, c) +
              (1 - a) * b * texel(c0, r0 + 1, c) + a * b * texel(c0 + 1, r0 + 1, c);
        }
      }
      for (int c = 0; c < ch; ++c) {
        out.pixels[(static_cast<size_t>(v) * static_cast<size_t>(out.width_px) +
                    static_cast<size_t>(u)) *
                       static_cast<size_t>(ch) +
                   static_cast<size_t>(c)] =
            static_cast<std::uint8_t>(
                std::clamp(std::lround(sum[static_cast<size_t>(c)] / 4.0), 0L, 255L));
      }
    }
  }
  return out;
}

}  // namespace autopilot::omni
