#pragma once
// The 360-degree catadioptric camera of the thesis: a pinhole camera on the axis of an axially
// symmetric convex mirror, looking down at it, and its unwarping into a cylindrical panorama.
//
// Model (meridian half-plane through the axis; x = distance from the axis, z = height above the
// mirror's base plane, metres): the mirror profile z = f(x) for x in [0, rim_radius_m]; the
// camera's focus (pinhole) at (0, H), H = focus_height_m, optical axis down the mirror axis.
// An image point at radius rho (px) from the image centre is a ray at phi = atan(rho / F) from
// the axis (F = focal_length_px); it meets the mirror at x with x = (H - f(x)) tan(phi); there
// the surface is tilted down by alpha = atan(-f'(x)) and the law of reflection sends the ray out
// at elevation theta = pi/2 - phi - 2 alpha above the horizontal; it meets a cylinder of radius
// Rc = cylinder_radius_m around the axis at height h = f(x) + (Rc - x) tan(theta).
// Constraints (rejected with the reason by Create()): the profile is monotonic (f' <= 0: it falls
// from the axis to the rim), convex up (f'' <= 0: alpha never decreases outwards), below the
// focus; the camera sees each mirror point once (tan(phi) grows with x, i.e. the tangent at
// every x crosses the axis below the focus: f(x) - x f'(x) < H); every reflected ray leaves
// outwards (|theta| < pi/2) and the mapping from image radius to theta and to h is unique
// (strictly decreasing over the used radii).
//
// Image frame: OpenCV pixels (x right, y down), centre (centre_x_px, centre_y_px); seen from
// above, the mirror frame's +x is image right and its +y image up. Panorama: column c looks at
// azimuth psi = -2 pi c / width (clockwise from the mirror's +x, as a viewer on the axis turns
// right), rows are linear in the cylinder height h from the highest (row 0) to the lowest.
// Thread-safety: the model is immutable after Create(); const methods keep no state.
// Edges: image radii outside [inner_radius_px, rim radius] have no ray (valid = false); pixels of
// the panorama whose source falls outside the image are black.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::omni {

enum class MirrorType { kCone, kSphere, kParaboloid, kSampled };

// "cone", "sphere", "paraboloid", "sampled"; an unknown name is an error.
core::StatusOr<MirrorType> ParseMirrorType(const std::string& name);
const char* MirrorTypeName(MirrorType type);

struct MirrorProfile {
  MirrorType type = MirrorType::kSphere;
  double rim_radius_m = 0.03;  // radius of the mirror's base, (0, 1]
  // kCone: apex height above the base, f(x) = cone_height_m (1 - x / rim), (0, 1].
  double cone_height_m = 0.03;
  // kSphere: radius of the sphere whose cap is the mirror, > rim_radius_m, <= 10.
  double sphere_radius_m = 0.04;
  // kParaboloid: f(x) = paraboloid_height_m (1 - (x / rim)^2), (0, 1].
  double paraboloid_height_m = 0.02;
  // kSampled: heights z (m) at radii x (m), x strictly increasing from 0 to rim_radius_m; at
  // least 4 samples; interpolated by monotone cubic Hermite (Fritsch-Carlson).
  std::vector<double> sample_x_m;
  std::vector<double> sample_z_m;
};

struct CatadioptricOptions {
  MirrorProfile mirror;
  double focus_height_m = 0.12;     // H, pinhole above the mirror base, (0, 10]
  double focal_length_px = 1200.0;  // F, (0, 1e5]
  int image_width_px = 1000;        // the omnidirectional image, [16, 20000]
  int image_height_px = 1000;
  double centre_x_px = 499.5;  // image of the mirror axis, inside the image
  double centre_y_px = 499.5;
  // Radii below this see the camera's own reflection and are not unwarped, px, [0, rim).
  // 0 = 10 % of the rim's image radius.
  double inner_radius_px = 0.0;
  double cylinder_radius_m = 2.0;  // Rc, the scene cylinder for h, (rim_radius_m, 1000]
  int panorama_width_px = 1440;    // [16, 20000]
  // [0, 20000]; 0 = the image radii used (about one row per radial pixel).
  int panorama_height_px = 0;

  core::Status Validate() const;
};

// One image radius traced through the mirror.
struct MirrorRay {
  bool valid = false;
  double ray_angle_rad = 0.0;  // phi, from the optical axis
  double mirror_x_m = 0.0;     // where it meets the mirror
  double mirror_z_m = 0.0;
  double surface_tilt_rad = 0.0;   // alpha
  double elevation_rad = 0.0;      // theta, above the horizontal
  double cylinder_height_m = 0.0;  // h
};

struct PanoramaReport {
  int width_px = 0;
  int height_px = 0;
  double inner_radius_px = 0.0;
  double rim_radius_px = 0.0;
  double max_elevation_deg = 0.0;  // at the inner radius (top row)
  double min_elevation_deg = 0.0;  // at the rim (bottom row)
  double vertical_fov_deg = 0.0;
  double top_height_m = 0.0;  // h of row 0 and of the last row
  double bottom_height_m = 0.0;
  // Image radius pixels per degree of elevation: least and most over the used radii (the
  // source resolution of a panorama row), and the mean.
  double min_vertical_px_per_deg = 0.0;
  double max_vertical_px_per_deg = 0.0;
  double mean_vertical_px_per_deg = 0.0;
  // Image pixels per degree of azimuth at the inner radius and at the rim.
  double inner_horizontal_px_per_deg = 0.0;
  double rim_horizontal_px_per_deg = 0.0;
  double panorama_px_per_deg_horizontal = 0.0;
};

// Remap tables: for each panorama pixel (row-major), the omni image position to sample, px.
struct RemapTables {
  int width_px = 0;
  int height_px = 0;
  std::vector<float> map_x_px;
  std::vector<float> map_y_px;
  std::vector<double> row_height_m;  // h of each row
};

// An 8-bit image, 1 or 3 channels interleaved, row-major without padding.
struct Image {
  int width_px = 0;
  int height_px = 0;
  int channels = 1;
  std::vector<std::uint8_t> pixels;
  bool Valid() const;
};

class CatadioptricModel {
 public:
  // Validates the options and the thesis's constraints on the mirror; the reason on failure.
  static core::StatusOr<CatadioptricModel> Create(const CatadioptricOptions& options);

  double MirrorHeight(double x_m) const;  // f(x), m
  double MirrorSlope(double x_m) const;   // f'(x)
  MirrorRay TraceRadius(double image_radius_px) const;

  // Panorama geometry, resolution and field of view.
  PanoramaReport Report() const;
  RemapTables BuildRemap() const;

  // The panorama of `omni` (cv::remap, bilinear); an error when the image is not the size of
  // the options.
  core::StatusOr<Image> Unwarp(const Image& omni, const RemapTables& tables) const;

  // The forward model: the omnidirectional image of a textured cylinder around the mirror.
  // `texture` covers azimuth [0, 2 pi) left to right as the panorama's columns do and heights
  // top_height_m (row 0) to bottom_height_m (last row) of Report(); sampled bilinearly, 2 x 2
  // rays per pixel, traced exactly. Pixels outside the used annulus are black.
  core::StatusOr<Image> Render(const Image& texture) const;

  const CatadioptricOptions& options() const { return options_; }
  double inner_radius_px() const { return inner_radius_px_; }
  double rim_radius_px() const { return rim_radius_px_; }

 private:
  explicit CatadioptricModel(const CatadioptricOptions& options);
  core::Status CheckConstraints() const;
  double RadiusForHeight(double height_m) const;  // inverse of h(rho) by the sampled table

  CatadioptricOptions options_;
  std::vector<double> slopes_;  // sampled profile: Hermite tangents at the samples
  double inner_radius_px_ = 0.0;
  double rim_radius_px_ = 0.0;
  // h(rho) sampled from the inner radius to the rim (strictly decreasing).
  std::vector<double> table_radius_px_;
  std::vector<double> table_height_m_;
};

}  // namespace autopilot::omni
