#include "autopilot/omni/catadioptric.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace autopilot::omni {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A 30 mm mirror 120 mm below the focus, seen at 281 px rim radius in a 600 x 600 image.
CatadioptricOptions BaseOptions(MirrorType type) {
  CatadioptricOptions o;
  o.mirror.type = type;
  o.mirror.rim_radius_m = 0.03;
  o.mirror.cone_height_m = 0.03;
  o.mirror.sphere_radius_m = 0.04;
  o.mirror.paraboloid_height_m = 0.02;
  o.focus_height_m = 0.12;
  o.focal_length_px = 1125.0;
  o.image_width_px = 600;
  o.image_height_px = 600;
  o.centre_x_px = 299.5;
  o.centre_y_px = 301.0;
  o.inner_radius_px = 75.0;
  o.cylinder_radius_m = 2.0;
  o.panorama_width_px = 720;
  o.panorama_height_px = 0;
  return o;
}

// The sphere profile given as 16 samples.
CatadioptricOptions SampledSphere() {
  CatadioptricOptions o = BaseOptions(MirrorType::kSampled);
  const double r = 0.04;
  const double rim = 0.03;
  for (int i = 0; i < 16; ++i) {
    const double x = rim * i / 15.0;
    o.mirror.sample_x_m.push_back(x);
    o.mirror.sample_z_m.push_back(std::sqrt(r * r - x * x) - std::sqrt(r * r - rim * rim));
  }
  return o;
}

CatadioptricModel MakeModel(const CatadioptricOptions& o) {
  auto m = CatadioptricModel::Create(o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(m).value();
}

TEST(CatadioptricTest, FortyFiveDegreeConeReflectsToMinusPhi) {
  // alpha = 45 deg: theta = pi/2 - phi - pi/2 = -phi, the ray looks down as far as it came in.
  const CatadioptricModel model = MakeModel(BaseOptions(MirrorType::kCone));
  for (double rho : {80.0, 150.0, 250.0}) {
    const MirrorRay ray = model.TraceRadius(rho);
    ASSERT_TRUE(ray.valid);
    EXPECT_NEAR(ray.surface_tilt_rad, kPi / 4, 1e-12);
    EXPECT_NEAR(ray.elevation_rad, -std::atan(rho / 1125.0), 1e-9);
    // The point is on the ray from the focus and on the mirror.
    EXPECT_NEAR(ray.mirror_x_m, (0.12 - ray.mirror_z_m) * rho / 1125.0, 1e-9);
    EXPECT_NEAR(ray.mirror_z_m, 0.03 * (1 - ray.mirror_x_m / 0.03), 1e-12);
  }
}

// The closed form theta = pi/2 - phi - 2 alpha against the vector law of reflection
// r = d - 2 (d . n) n, on curved mirrors.
TEST(CatadioptricTest, ElevationMatchesVectorReflection) {
  for (MirrorType type : {MirrorType::kSphere, MirrorType::kParaboloid}) {
    const CatadioptricModel model = MakeModel(BaseOptions(type));
    for (double rho = 75.0; rho < model.rim_radius_px(); rho += 23.0) {
      const MirrorRay ray = model.TraceRadius(rho);
      ASSERT_TRUE(ray.valid) << rho;
      const double phi = ray.ray_angle_rad;
      const double dx = std::sin(phi);
      const double dz = -std::cos(phi);
      const double slope = model.MirrorSlope(ray.mirror_x_m);
      const double norm = std::hypot(slope, 1.0);
      const double nx = -slope / norm;
      const double nz = 1.0 / norm;
      const double dn = dx * nx + dz * nz;
      const double rx = dx - 2 * dn * nx;
      const double rz = dz - 2 * dn * nz;
      EXPECT_NEAR(ray.elevation_rad, std::atan2(rz, rx), 1e-9) << MirrorTypeName(type) << rho;
      const double expected_h =
          ray.mirror_z_m + (2.0 - ray.mirror_x_m) * rz / rx;  // cylinder of 2 m
      EXPECT_NEAR(ray.cylinder_height_m, expected_h, 1e-9);
    }
  }
}

// A scene of dark Gaussian dots on a grey cylinder, rendered through the model and unwarped:
// every dot must come back where it was on the cylinder. Tolerances: dot centroid within 0.2 px
// of the truth (panorama pixels), mean absolute intensity error under 2 grey levels (the render's
// supersampling and two bilinear resamplings blur the dots slightly).
struct Dot {
  double col;
  double row;
};

Image DotTexture(int width, int height, std::vector<Dot>* dots) {
  Image t;
  t.width_px = width;
  t.height_px = height;
  t.channels = 1;
  t.pixels.assign(static_cast<size_t>(width * height), 0);
  for (int r = 14; r < height - 14; r += 28) {
    for (int c = 10; c < width; c += 30) dots->push_back({c + 0.37 * (r % 3), r + 0.25});
  }
  const double sigma = 3.0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      double v = 200.0;
      for (const Dot& d : *dots) {
        double ddx = std::abs(x - d.col);
        ddx = std::min(ddx, width - ddx);
        const double ddy = y - d.row;
        if (ddx > 12 || std::abs(ddy) > 12) continue;
        v -= 150.0 * std::exp(-(ddx * ddx + ddy * ddy) / (2 * sigma * sigma));
      }
      t.pixels[static_cast<size_t>(y * width + x)] = static_cast<std::uint8_t>(std::lround(v));
    }
  }
  return t;
}

class RoundTripTest : public ::testing::TestWithParam<int> {};

TEST_P(RoundTripTest, UnwarpRecoversRenderedScene) {
  const CatadioptricOptions options =
      GetParam() == 3 ? SampledSphere() : BaseOptions(static_cast<MirrorType>(GetParam()));
  const CatadioptricModel model = MakeModel(options);
  const PanoramaReport report = model.Report();
  std::vector<Dot> dots;
  const Image texture = DotTexture(report.width_px, report.height_px, &dots);
  const auto omni = model.Render(texture);
  ASSERT_TRUE(omni.ok()) << omni.status().ToString();
  const RemapTables tables = model.BuildRemap();
  const auto pano = model.Unwarp(*omni, tables);
  ASSERT_TRUE(pano.ok()) << pano.status().ToString();
  ASSERT_EQ(pano->width_px, report.width_px);
  ASSERT_EQ(pano->height_px, report.height_px);

  const auto at = [&](const Image& im, int x, int y) {
    return static_cast<double>(im.pixels[static_cast<size_t>(y * im.width_px + x)]);
  };
  double worst_px = 0.0;
  double sum_err = 0.0;
  for (const Dot& d : dots) {
    // Darkness-weighted centroid in a 17 x 17 window around the true position.
    double w_sum = 0.0;
    double cx = 0.0;
    double cy = 0.0;
    const int x0 = static_cast<int>(std::lround(d.col));
    const int y0 = static_cast<int>(std::lround(d.row));
    for (int dy = -8; dy <= 8; ++dy) {
      for (int dx = -8; dx <= 8; ++dx) {
        const int y = std::clamp(y0 + dy, 0, pano->height_px - 1);
        const int x = ((x0 + dx) % pano->width_px + pano->width_px) % pano->width_px;
        const double w = std::max(0.0, 200.0 - at(*pano, x, y));
        w_sum += w;
        cx += w * (x0 + dx);
        cy += w * (y0 + dy);
      }
    }
    ASSERT_GT(w_sum, 0.0);
    const double err = std::hypot(cx / w_sum - d.col, cy / w_sum - d.row);
    worst_px = std::max(worst_px, err);
    sum_err += err;
  }
  double abs_sum = 0.0;
  int n = 0;
  for (int y = 2; y < pano->height_px - 2; ++y) {
    for (int x = 0; x < pano->width_px; ++x) {
      abs_sum += std::abs(at(*pano, x, y) - at(texture, x, y));
      ++n;
    }
  }
  std::printf(
      "[ omni ] %s: %d x %d panorama, fov %.1f deg (%.1f to %.1f), vertical %.2f-%.2f px/deg, "
      "horizontal %.2f-%.2f px/deg; %zu dots: mean %.3f px, worst %.3f px; mean abs %.2f grey\n",
      MirrorTypeName(options.mirror.type), report.width_px, report.height_px,
      report.vertical_fov_deg, report.min_elevation_deg, report.max_elevation_deg,
      report.min_vertical_px_per_deg, report.max_vertical_px_per_deg,
      report.inner_horizontal_px_per_deg, report.rim_horizontal_px_per_deg, dots.size(),
      sum_err / static_cast<double>(dots.size()), worst_px, abs_sum / n);
  EXPECT_LT(worst_px, 0.2);
  EXPECT_LT(abs_sum / n, 2.0);
  EXPECT_GT(report.vertical_fov_deg, 10.0);
}

INSTANTIATE_TEST_SUITE_P(Mirrors, RoundTripTest, ::testing::Values(0, 1, 2, 3));

TEST(CatadioptricTest, SampledSphereMatchesAnalyticSphere) {
  const CatadioptricModel sphere = MakeModel(BaseOptions(MirrorType::kSphere));
  const CatadioptricModel sampled = MakeModel(SampledSphere());
  double worst_deg = 0.0;
  for (double rho = sphere.inner_radius_px(); rho < sphere.rim_radius_px(); rho += 5.0) {
    worst_deg = std::max(worst_deg, std::abs(sampled.TraceRadius(rho).elevation_rad -
                                             sphere.TraceRadius(rho).elevation_rad) *
                                        180.0 / kPi);
  }
  std::printf("[ omni ] sampled sphere (16 samples) vs analytic: worst elevation error %.3f deg\n",
              worst_deg);
  EXPECT_LT(worst_deg, 0.5);
}

std::string CreateError(const CatadioptricOptions& o) {
  const auto m = CatadioptricModel::Create(o);
  return m.ok() ? std::string("ok") : m.status().message();
}

TEST(CatadioptricTest, RejectsMirrorsThatBreakTheConstraints) {
  CatadioptricOptions rising = BaseOptions(MirrorType::kSampled);
  rising.mirror.sample_x_m = {0.0, 0.01, 0.02, 0.03};
  rising.mirror.sample_z_m = {0.02, 0.018, 0.019, 0.0};
  EXPECT_NE(CreateError(rising).find("not monotonic"), std::string::npos) << CreateError(rising);

  // Falling but flattening outwards (a concave bowl rim): not convex up.
  CatadioptricOptions bowl = BaseOptions(MirrorType::kSampled);
  for (int i = 0; i <= 8; ++i) {
    const double x = 0.03 * i / 8.0;
    bowl.mirror.sample_x_m.push_back(x);
    bowl.mirror.sample_z_m.push_back(20.0 * (0.03 - x) * (0.03 - x));
  }
  EXPECT_NE(CreateError(bowl).find("not convex up"), std::string::npos) << CreateError(bowl);

  CatadioptricOptions tall = BaseOptions(MirrorType::kCone);
  tall.mirror.cone_height_m = 0.15;
  EXPECT_NE(CreateError(tall).find("reaches the focus"), std::string::npos) << CreateError(tall);

  // A near-hemisphere just under the focus: the outer rays graze it.
  CatadioptricOptions grazing = BaseOptions(MirrorType::kSphere);
  grazing.mirror.sphere_radius_m = 0.031;
  grazing.focus_height_m = 0.05;
  EXPECT_NE(CreateError(grazing).find("not unique"), std::string::npos) << CreateError(grazing);

  CatadioptricOptions small_sphere = BaseOptions(MirrorType::kSphere);
  small_sphere.mirror.sphere_radius_m = 0.02;
  EXPECT_NE(CreateError(small_sphere).find("sphere_radius_m"), std::string::npos);

  CatadioptricOptions inner = BaseOptions(MirrorType::kSphere);
  inner.inner_radius_px = 5000.0;
  EXPECT_NE(CreateError(inner).find("inner_radius_px"), std::string::npos);

  EXPECT_FALSE(ParseMirrorType("hyperboloid").ok());
  EXPECT_TRUE(ParseMirrorType("cone").ok());
}

TEST(CatadioptricTest, UnwarpRejectsWrongImageSize) {
  const CatadioptricModel model = MakeModel(BaseOptions(MirrorType::kSphere));
  Image small;
  small.width_px = 100;
  small.height_px = 100;
  small.pixels.assign(100 * 100, 0);
  EXPECT_FALSE(model.Unwarp(small, model.BuildRemap()).ok());
}

}  // namespace
}  // namespace autopilot::omni
