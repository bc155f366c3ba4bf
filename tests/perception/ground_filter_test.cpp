#include "autopilot/perception/ground_filter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <tuple>
#include <vector>

namespace autopilot::perception {
namespace {

using Outcome = GroundFilterResult::Outcome;
using Key = std::tuple<int, int, int>;

constexpr float kLeaf = 0.05F;

// Voxel of a point as PCL's VoxelGrid computes it: floor(p / leaf) on a grid anchored at 0.
Key VoxelOf(const Eigen::Vector3f& p) {
  const float inv = 1.0F / kLeaf;
  return {static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
          static_cast<int>(std::floor(p.z() * inv))};
}

std::set<Key> Voxels(const std::vector<Eigen::Vector3f>& points) {
  std::set<Key> voxels;
  for (const auto& p : points) voxels.insert(VoxelOf(p));
  return voxels;
}

struct Scene {
  Eigen::Vector3f ground_normal;  // unit, z > 0; the plane passes through the origin
  std::vector<Eigen::Vector3f> ground;
  std::vector<Eigen::Vector3f> box;
  Eigen::AlignedBox3f box_bounds;
};

// Ground tilted 3 deg about (1, 1, 0), 1 cm noise, from x 0.5..5 m and y -2..2 m, with a 0.5 m
// cube standing on it at x 2.5..3.0, y -0.25..0.25 (the ground under the cube is hidden).
Scene MakeGroundAndBox() {
  Scene s;
  const float tilt_rad = 3.0F * std::numbers::pi_v<float> / 180.0F;
  s.ground_normal = Eigen::AngleAxisf(tilt_rad, Eigen::Vector3f(1.0F, 1.0F, 0.0F).normalized()) *
                    Eigen::Vector3f::UnitZ();
  const Eigen::Vector3f n = s.ground_normal;
  auto ground_z = [&](float x, float y) { return -(n.x() * x + n.y() * y) / n.z(); };
  std::mt19937 rng(42);
  std::normal_distribution<float> noise(0.0F, 0.01F);
  const float x0 = 2.5F, x1 = 3.0F, y0 = -0.25F, y1 = 0.25F, height = 0.5F;
  for (int i = 0; i < 180; ++i) {
    for (int j = 0; j < 160; ++j) {
      const float x = 0.5F + 0.025F * static_cast<float>(i);
      const float y = -2.0F + 0.025F * static_cast<float>(j);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) continue;
      s.ground.emplace_back(x, y, ground_z(x, y) + noise(rng));
    }
  }
  // Faces of the cube at 2 cm spacing; its base follows the ground.
  const int steps = 25;
  for (int a = 0; a <= steps; ++a) {
    for (int b = 0; b <= steps; ++b) {
      const float u = static_cast<float>(a) / steps;
      const float v = static_cast<float>(b) / steps;
      const float x = x0 + u * (x1 - x0);
      const float y = y0 + u * (y1 - y0);
      const float h = v * height;
      s.box.emplace_back(x, y0, ground_z(x, y0) + h);
      s.box.emplace_back(x, y1, ground_z(x, y1) + h);
      s.box.emplace_back(x0, y, ground_z(x0, y) + h);
      s.box.emplace_back(x1, y, ground_z(x1, y) + h);
      const float top_y = y0 + v * (y1 - y0);
      s.box.emplace_back(x, top_y, ground_z(x, top_y) + height);
    }
  }
  s.box_bounds = Eigen::AlignedBox3f(Eigen::Vector3f(x0, y0, -1.0F), Eigen::Vector3f(x1, y1, 1.0F));
  return s;
}

GroundFilter MakeFilter(const GroundFilter::Options& options = {}) {
  auto filter = GroundFilter::Create(options);
  EXPECT_TRUE(filter.ok()) << filter.status().ToString();
  return std::move(filter).value();
}

TEST(GroundFilterTest, RemovesTiltedNoisyGroundAndKeepsTheBox) {
  const Scene scene = MakeGroundAndBox();
  std::vector<Eigen::Vector3f> all = scene.ground;
  all.insert(all.end(), scene.box.begin(), scene.box.end());
  const GroundFilter filter = MakeFilter();
  const GroundFilter::Options& o = filter.options();
  ASSERT_EQ(o.voxel_leaf_size_m, kLeaf);

  const GroundFilterResult r = filter.Filter(all);
  ASSERT_TRUE(r.ground_found);
  EXPECT_EQ(r.outcome, Outcome::kGroundRemoved);
  EXPECT_EQ(r.input_point_count, static_cast<int>(all.size()));

  // Voxel grid: one point per occupied voxel, exactly.
  const std::set<Key> all_voxels = Voxels(all);
  const std::set<Key> ground_voxels = Voxels(scene.ground);
  EXPECT_EQ(r.downsampled_point_count, static_cast<int>(all_voxels.size()));
  EXPECT_EQ(r.ground_inlier_count + static_cast<int>(r.obstacle_points_base.size()),
            r.downsampled_point_count);

  // Plane normal within 1 deg of the truth, plane through the origin within 1 cm.
  const Eigen::Vector3f normal = r.ground_plane_base.head<3>();
  EXPECT_NEAR(normal.norm(), 1.0F, 1e-5F);
  // atan2 of |cross| and dot keeps precision at small angles, where acos of a float does not.
  const auto angle_deg = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0F / std::numbers::pi_v<float>;
  };
  const float normal_error_deg = angle_deg(normal, scene.ground_normal);
  EXPECT_NEAR(angle_deg(normal, Eigen::Vector3f::UnitZ()), 3.0F, 1.0F);
  EXPECT_LT(normal_error_deg, 1.0F);
  EXPECT_LT(std::abs(r.ground_plane_base.w()), 0.01F);

  // Obstacles: the box voxels standing clear of the ground band are all kept (lower bound), and
  // no more than the box's voxels (upper bound); ground leaking through stays under 0.5 %.
  const Eigen::AlignedBox3f near_box(scene.box_bounds.min() - Eigen::Vector3f::Constant(kLeaf),
                                     scene.box_bounds.max() + Eigen::Vector3f::Constant(kLeaf));
  int kept_in_box = 0;
  int leaked_ground = 0;
  for (const auto& p : r.obstacle_points_base) {
    (near_box.contains(p) ? kept_in_box : leaked_ground) += 1;
  }
  std::set<Key> box_voxels = Voxels(scene.box);
  std::set<Key> clear_box_voxels;  // voxels whose points are all above the inlier band
  {
    std::set<Key> low;
    for (const auto& p : scene.box) {
      const float height_m = scene.ground_normal.dot(p);
      if (height_m <= o.distance_threshold_m + kLeaf) low.insert(VoxelOf(p));
    }
    for (const Key& k : box_voxels) {
      if (!low.count(k) && !ground_voxels.count(k)) clear_box_voxels.insert(k);
    }
  }
  ASSERT_GT(clear_box_voxels.size(), 300U);
  EXPECT_GE(kept_in_box, static_cast<int>(clear_box_voxels.size()));
  EXPECT_LE(kept_in_box, static_cast<int>(box_voxels.size()));
  EXPECT_LE(leaked_ground, static_cast<int>(0.005 * static_cast<double>(ground_voxels.size())));
  // Ground: at least 99 % of the ground-only voxels are removed as inliers.
  std::size_t ground_only = 0;
  for (const Key& k : ground_voxels) ground_only += box_voxels.count(k) ? 0U : 1U;
  EXPECT_GE(r.ground_inlier_count, static_cast<int>(0.99 * static_cast<double>(ground_only)));

  std::printf(
      "points %d -> voxels %d: ground inliers %d (ground-only voxels %zu), obstacles %zu "
      "(%d at the box: clear box voxels %zu, box voxels %zu; %d elsewhere), normal error "
      "%.4f deg, plane offset %.4f m\n",
      r.input_point_count, r.downsampled_point_count, r.ground_inlier_count, ground_only,
      r.obstacle_points_base.size(), kept_in_box, clear_box_voxels.size(), box_voxels.size(),
      leaked_ground, static_cast<double>(normal_error_deg),
      static_cast<double>(r.ground_plane_base.w()));
}

TEST(GroundFilterTest, WallOnlyHasNoGroundAndKeepsEverything) {
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0F, 0.01F);
  std::vector<Eigen::Vector3f> wall;
  for (int i = 0; i < 160; ++i) {
    for (int j = 0; j < 80; ++j) {
      wall.emplace_back(3.0F + noise(rng), -2.0F + 0.025F * static_cast<float>(i),
                        0.025F * static_cast<float>(j));
    }
  }
  const GroundFilterResult r = MakeFilter().Filter(wall);
  EXPECT_FALSE(r.ground_found);
  EXPECT_TRUE(r.outcome == Outcome::kNoPlane || r.outcome == Outcome::kPlaneTooNarrow)
      << static_cast<int>(r.outcome);
  EXPECT_EQ(r.ground_inlier_count, 0);
  EXPECT_EQ(static_cast<int>(r.obstacle_points_base.size()), r.downsampled_point_count);
  EXPECT_EQ(r.downsampled_point_count, static_cast<int>(Voxels(wall).size()));
  std::printf("wall: outcome %d, %d voxels kept\n", static_cast<int>(r.outcome),
              r.downsampled_point_count);
}

TEST(GroundFilterTest, NarrowStripIsNotGround) {
  // Three voxels wide strip of floor (e.g. seen past the foot of a wall): flat, spread 0.04 m
  // across, a line rather than a ground plane.
  std::vector<Eigen::Vector3f> strip;
  for (int i = 0; i < 160; ++i) {
    for (int j = 0; j < 3; ++j) {
      strip.emplace_back(2.01F + 0.05F * static_cast<float>(j),
                         -2.0F + 0.025F * static_cast<float>(i), 0.01F);
    }
  }
  const GroundFilterResult r = MakeFilter().Filter(strip);
  EXPECT_FALSE(r.ground_found);
  EXPECT_EQ(r.outcome, Outcome::kPlaneTooNarrow);
  EXPECT_EQ(static_cast<int>(r.obstacle_points_base.size()), r.downsampled_point_count);
}

TEST(GroundFilterTest, TableTopIsNotGround) {
  std::vector<Eigen::Vector3f> table;
  for (int i = 0; i < 40; ++i) {
    for (int j = 0; j < 40; ++j) {
      table.emplace_back(1.0F + 0.025F * static_cast<float>(i),
                         -0.5F + 0.025F * static_cast<float>(j), 0.8F);
    }
  }
  const GroundFilterResult r = MakeFilter().Filter(table);
  EXPECT_FALSE(r.ground_found);
  EXPECT_EQ(r.outcome, Outcome::kPlaneOffGround);
  EXPECT_NEAR(-r.ground_plane_base.w() / r.ground_plane_base.z(), 0.8F, 0.03F);
  EXPECT_EQ(static_cast<int>(r.obstacle_points_base.size()), r.downsampled_point_count);
}

TEST(GroundFilterTest, TooFewPointsKeepsThem) {
  std::vector<Eigen::Vector3f> few;
  for (int i = 0; i < 10; ++i) few.emplace_back(0.5F * static_cast<float>(i + 1), 0.0F, 0.0F);
  const GroundFilterResult r = MakeFilter().Filter(few);
  EXPECT_FALSE(r.ground_found);
  EXPECT_EQ(r.outcome, Outcome::kTooFewPoints);
  EXPECT_EQ(r.obstacle_points_base.size(), 10U);

  const GroundFilterResult empty = MakeFilter().Filter({});
  EXPECT_EQ(empty.outcome, Outcome::kTooFewPoints);
  EXPECT_TRUE(empty.obstacle_points_base.empty());
}

TEST(GroundFilterTest, DropsNonFiniteAndFarPoints) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> points = {
      {1.0F, 0.0F, 0.5F}, {nan, 0.0F, 0.0F}, {20.0F, 0.0F, 0.0F}, {2.0F, 1.0F, 0.5F}};
  const GroundFilterResult r = MakeFilter().Filter(points);
  EXPECT_EQ(r.input_point_count, 2);
  EXPECT_EQ(r.obstacle_points_base.size(), 2U);
}

TEST(GroundFilterTest, OptionsValidate) {
  GroundFilter::Options o;
  EXPECT_TRUE(o.Validate().ok());
  o.voxel_leaf_size_m = 0.0F;
  EXPECT_EQ(o.Validate().code(), core::StatusCode::kInvalidArgument);
  o = {};
  o.max_tilt_deg = 0.0F;  // PCL would drop the constraint
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.voxel_leaf_size_m = 0.01F;  // 2000^3 voxels over 10 m: beyond VoxelGrid's int32 index
  EXPECT_FALSE(o.Validate().ok());
  o.max_range_m = 5.0F;
  EXPECT_TRUE(o.Validate().ok());
  o = {};
  o.min_ground_inliers = 2;
  EXPECT_FALSE(GroundFilter::Create(o).ok());
}

}  // namespace
}  // namespace autopilot::perception
