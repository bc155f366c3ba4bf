#include "autopilot/estimation/map_matcher.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "autopilot/mapping/occupancy_grid.hpp"

namespace autopilot::estimation {
namespace {

using Ring = std::vector<Eigen::Vector2d>;

// The range along a ray from p in direction u to the nearest of the rings' edges; +inf if none.
double Cast(const std::vector<Ring>& rings, const Eigen::Vector2d& p, const Eigen::Vector2d& u) {
  double best = std::numeric_limits<double>::infinity();
  for (const Ring& r : rings) {
    for (std::size_t i = 0; i < r.size(); ++i) {
      const Eigen::Vector2d a = r[i], e = r[(i + 1) % r.size()] - r[i];
      const double den = u.x() * e.y() - u.y() * e.x();
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d w = a - p;
      const double t = (w.x() * e.y() - w.y() * e.x()) / den;  // along the ray
      const double s = (w.x() * u.y() - w.y() * u.x()) / den;  // along the edge
      if (t > 0 && s >= 0 && s <= 1) best = std::min(best, t);
    }
  }
  return best;
}

// A 720-beam, 10 m scan (base_link points) of `rings` from `truth`, with 1 cm range noise.
std::vector<Eigen::Vector2d> Scan(const std::vector<Ring>& rings, const Pose2d& truth,
                                  std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 720; ++i) {
    const double a = -M_PI + i * 2.0 * M_PI / 720;
    const Eigen::Vector2d u(std::cos(truth.yaw_rad + a), std::sin(truth.yaw_rad + a));
    const double r = Cast(rings, {truth.x_m, truth.y_m}, u);
    if (r > 10.0) continue;
    const double rn = r + noise(rng);
    pts.emplace_back(rn * std::cos(a), rn * std::sin(a));
  }
  return pts;
}

Ring Box(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

MapMatcher Make(const std::vector<Ring>& rings) {
  auto m = MapMatcher::Create(rings, MapMatcher::Options{});
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(m).value();
}

// A match that pins x, y and yaw at `truth`.
void ExpectPinnedAt(const MapMatch& m, const Pose2d& truth) {
  ASSERT_TRUE(m.valid) << m.reason;
  EXPECT_NEAR(m.pose.x_m, truth.x_m, 0.08);
  EXPECT_NEAR(m.pose.y_m, truth.y_m, 0.08);
  EXPECT_NEAR(m.pose.yaw_rad, truth.yaw_rad, 0.01);
  EXPECT_LT(m.covariance(0, 0), 0.1);
  EXPECT_LT(m.covariance(1, 1), 0.1);
}

TEST(MapMatcherTest, ACornerPinsThePoseFromAPriorMetresOff) {
  // Two buildings: the robot at a corner between them, the prior 3.4 m off and 0.03 rad turned.
  const std::vector<Ring> rings = {Box(2.0, 2.0, 20.0, 15.0), Box(-15.0, -12.0, -3.0, 1.0)};
  const Pose2d truth{0.5, -1.0, 0.3};
  const MapMatcher matcher = Make(rings);
  const MapMatch m = matcher.Match(Scan(rings, truth, 1), {3.5, -2.6, 0.33});
  ExpectPinnedAt(m, truth);
  EXPECT_LT(m.covariance(2, 2), 0.01);
  EXPECT_GT(m.inliers, 100);
  EXPECT_NEAR(m.offset_m, std::hypot(3.0, 1.6), 0.1);
}

TEST(MapMatcherTest, ALoneWallCorrectsAcrossItAndLeavesAlongItLoose) {
  // An 80 m east-west facade 4 m north of the robot: y is known, x is not.
  const std::vector<Ring> rings = {Box(-40.0, 4.0, 40.0, 12.0)};
  const Pose2d truth{0.0, 0.0, 0.0};
  const MapMatcher matcher = Make(rings);
  const MapMatch m = matcher.Match(Scan(rings, truth, 2), {2.5, 1.2, 0.0});
  ASSERT_TRUE(m.valid) << m.reason;
  EXPECT_NEAR(m.pose.y_m, 0.0, 0.08);
  EXPECT_LT(m.covariance(1, 1), 0.1);
  EXPECT_GT(m.covariance(0, 0), 100.0);  // "the map does not tell"
  EXPECT_NEAR(m.pose.x_m, 2.5, 0.05);    // and the pose keeps the prior's x
}

// The campaign's Hale Library start: the first fixes, multipath beside the building, put the
// prior 10 m off while the filter claims 3.8 m. The window then spans three of the prior's
// sigmas (at most max_search_radius_m), and the corner is found from there; the default 6 m
// window does not reach it.
TEST(MapMatcherTest, AnUncertainPriorWidensTheWindowToItsSigmas) {
  const std::vector<Ring> rings = {Box(2.0, 2.0, 20.0, 15.0), Box(-15.0, -12.0, -3.0, 1.0)};
  const Pose2d truth{0.5, -1.0, 0.3};
  const Pose2d prior{7.5, 5.5, 0.31};  // 9.5 m off
  const MapMatcher matcher = Make(rings);
  EXPECT_DOUBLE_EQ(matcher.SearchRadius(0.0), 6.0);
  EXPECT_DOUBLE_EQ(matcher.SearchRadius(1.5), 6.0);
  EXPECT_DOUBLE_EQ(matcher.SearchRadius(3.0), 9.0);
  EXPECT_DOUBLE_EQ(matcher.SearchRadius(50.0), 12.0);
  EXPECT_DOUBLE_EQ(matcher.SearchRadius(std::numeric_limits<double>::quiet_NaN()), 6.0);
  const std::vector<Eigen::Vector2d> scan = Scan(rings, truth, 5);
  const MapMatch narrow = matcher.Match(scan, prior);
  EXPECT_FALSE(narrow.valid &&
               std::hypot(narrow.pose.x_m - truth.x_m, narrow.pose.y_m - truth.y_m) < 1.0)
      << "the 6 m window reached the truth 9.5 m away";
  const MapMatch wide = matcher.Match(scan, prior, nullptr, 3.8);
  ASSERT_TRUE(wide.valid) << wide.reason;
  EXPECT_NEAR(wide.pose.x_m, truth.x_m, 0.08);
  EXPECT_NEAR(wide.pose.y_m, truth.y_m, 0.08);
  EXPECT_NEAR(wide.offset_m, std::hypot(7.0, 6.5), 0.1);
  MapMatcher::Options bad;
  bad.max_search_radius_m = 5.0;  // below search_radius_m
  EXPECT_FALSE(MapMatcher::Create(rings, bad).ok());
  bad = {};
  bad.prior_sigmas = -1.0;
  EXPECT_FALSE(MapMatcher::Create(rings, bad).ok());
}

TEST(MapMatcherTest, ThingsTheMapLacksDiluteButDoNotMoveTheMatch) {
  const std::vector<Ring> rings = {Box(2.0, 2.0, 20.0, 15.0), Box(-15.0, -12.0, -3.0, 1.0)};
  // Parked cars and a bin the map does not have.
  std::vector<Ring> world = rings;
  world.push_back(Box(1.0, -3.0, 2.8, -2.2));
  world.push_back(Box(-2.0, 0.5, -1.6, 0.9));
  world.push_back(Box(3.0, -0.5, 4.8, 0.3));
  const Pose2d truth{0.5, -1.0, 0.3};
  const MapMatch m = Make(rings).Match(Scan(world, truth, 3), {2.0, 0.5, 0.31});
  ASSERT_TRUE(m.valid) << m.reason;
  EXPECT_NEAR(m.pose.x_m, truth.x_m, 0.1);
  EXPECT_NEAR(m.pose.y_m, truth.y_m, 0.1);
  EXPECT_LT(m.inliers, m.points);
}

TEST(MapMatcherTest, NoWallsTooFewPointsOrABadPriorAreNoMatchWithTheReason) {
  const std::vector<Ring> rings = {Box(100.0, 100.0, 120.0, 120.0)};
  const MapMatcher matcher = Make(rings);
  // Points that hit something, but no mapped wall anywhere near.
  std::vector<Eigen::Vector2d> scan;
  for (int i = 0; i < 200; ++i) scan.emplace_back(3.0, -2.0 + 0.02 * i);
  MapMatch m = matcher.Match(scan, {0.0, 0.0, 0.0});
  EXPECT_FALSE(m.valid);
  EXPECT_NE(m.reason.find("no mapped wall"), std::string::npos) << m.reason;
  m = matcher.Match({{1.0, 0.0}, {2.0, 0.0}}, {100.0, 95.0, 0.0});
  EXPECT_FALSE(m.valid);
  EXPECT_NE(m.reason.find("only 2 scan points"), std::string::npos) << m.reason;
  m = matcher.Match(scan, {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0});
  EXPECT_FALSE(m.valid);
  // Walls in range, but the scan is of something else (a round kiosk the map lacks): a wall can
  // touch a circle, never run along it, so few points are inliers at any pose.
  std::vector<Eigen::Vector2d> kiosk;
  for (int i = 0; i < 200; ++i) {
    const double a = 2.0 * M_PI * i / 200;
    kiosk.emplace_back(3.0 + 1.5 * std::cos(a), 1.5 * std::sin(a));
  }
  const MapMatch off = matcher.Match(kiosk, {95.0, 110.0, 0.0});
  EXPECT_FALSE(off.valid);
  EXPECT_FALSE(off.reason.empty());
  MapMatcher::Options bad;
  bad.search_step_m = 0.01;  // below the resolution
  EXPECT_FALSE(MapMatcher::Create(rings, bad).ok());
}

// A site whose outlines were traced 1.2 m too far east: matched against them the pose is off by
// that much; against the lidar map a drive through the true site drew (mapping::OccupancyGrid
// from scans at their true poses, map_server's 5 cm cells) it is right, alone or with the
// outlines beside it.
TEST(MapMatcherTest, ALidarMapOfTheSiteHoldsWhereItsOutlinesAreOff) {
  const std::vector<Ring> world = {Box(2.0, 2.0, 20.0, 15.0), Box(-15.0, -12.0, -3.0, 1.0),
                                   Box(4.0, -14.0, 9.0, -4.0)};
  std::vector<Ring> outlines = world;
  for (Ring& r : outlines) {
    for (Eigen::Vector2d& p : r) p.x() += 1.2;
  }
  std::vector<Eigen::Vector3d> poses;
  std::vector<std::vector<Eigen::Vector2d>> scans;
  for (int k = 0; k < 30; ++k) {
    const Pose2d at{-2.0 + 0.2 * k, -2.5 + 0.05 * k, 0.1 * k};
    poses.emplace_back(at.x_m, at.y_m, at.yaw_rad);
    scans.push_back(Scan(world, at, static_cast<std::uint32_t>(100 + k)));
  }
  auto grid = mapping::OccupancyGrid::Build(poses, scans, {});
  ASSERT_TRUE(grid.ok()) << grid.status().ToString();
  const LidarWallMap lidar_map{grid->origin(), grid->resolution_m(), grid->width(),
                               grid->height(), grid->CellClasses()};

  const Pose2d truth{0.8, -1.5, -0.4};
  const Pose2d prior{1.6, -0.9, -0.42};
  const std::vector<Eigen::Vector2d> scan = Scan(world, truth, 7);
  const MapMatch off = Make(outlines).Match(scan, prior);
  auto lidar = MapMatcher::Create({}, MapMatcher::Options{}, {}, lidar_map);
  ASSERT_TRUE(lidar.ok()) << lidar.status().ToString();
  EXPECT_EQ(lidar->wall_count(), 0u);
  EXPECT_TRUE(lidar->has_lidar_map());
  const MapMatch m = lidar->Match(scan, prior);
  ExpectPinnedAt(m, truth);
  if (off.valid) {
    EXPECT_GT(std::abs(off.pose.x_m - truth.x_m), 1.0);
  }
  // Both: where the lidar saw, its walls alone; the outlines' 1.2 m shift does not drag it.
  auto both = MapMatcher::Create(outlines, MapMatcher::Options{}, {}, lidar_map);
  ASSERT_TRUE(both.ok());
  const MapMatch b = both->Match(scan, prior);
  ASSERT_TRUE(b.valid) << b.reason;
  EXPECT_NEAR(b.pose.x_m, truth.x_m, 0.15);
  EXPECT_NEAR(b.pose.y_m, truth.y_m, 0.1);
  std::printf("outlines 1.2 m off: %s x %+.3f m; lidar map: x %+.3f y %+.3f m; both: x %+.3f m\n",
              off.valid ? "match" : off.reason.c_str(), off.pose.x_m - truth.x_m,
              m.pose.x_m - truth.x_m, m.pose.y_m - truth.y_m, b.pose.x_m - truth.x_m);
  // Beyond the lidar map the outlines hold: a prior far from where it saw matches them.
  const Pose2d away{30.0, 8.5, 0.0};
  const std::vector<Ring> far_world = {Box(24.0, 10.0, 40.0, 20.0), Box(24.0, -5.0, 29.0, 7.0)};
  std::vector<Ring> with_far = outlines;
  with_far.insert(with_far.end(), far_world.begin(), far_world.end());
  auto mixed = MapMatcher::Create(with_far, MapMatcher::Options{}, {}, lidar_map);
  ASSERT_TRUE(mixed.ok());
  const MapMatch f = mixed->Match(Scan(far_world, away, 8), {30.4, 8.2, 0.02});
  ASSERT_TRUE(f.valid) << f.reason;
  EXPECT_NEAR(f.pose.x_m, away.x_m, 0.08);
  EXPECT_NEAR(f.pose.y_m, away.y_m, 0.08);
  // A malformed lidar map is refused, and it has no sides.
  LidarWallMap short_map = lidar_map;
  short_map.cells.pop_back();
  EXPECT_FALSE(MapMatcher::Create({}, {}, {}, short_map).ok());
  EXPECT_FALSE(MapMatcher::Create({Box(0, 0, 1, 1)}, {}, {0}, lidar_map).ok());
}

// The campaign's Gatehouse start: an 8 m square building, the robot 0.5 m west of its west face
// looking at it, so the scan is one wall 0.5 m ahead. Inside the building, 0.5 m west of its
// east face, the same line fits as well; the first fixes put the prior there. Buildings are
// solid, so that pose is never a match, and with the prior close enough the true one is found.
TEST(MapMatcherTest, AWallNeverMatchesItsBuildingsFarFaceSeenFromInside) {
  const std::vector<Ring> rings = {Box(8.0, -4.0, 16.0, 4.0)};
  const Pose2d truth{7.5, 0.0, 0.0};
  const std::vector<Eigen::Vector2d> scan = Scan(rings, truth, 5);
  const Pose2d inside{15.5, -1.0, 0.0};  // 8 m off: beyond the 6 m window

  MapMatcher::Options thin;
  thin.solid_buildings = false;          // walls seen from either side, as before
  thin.max_seen_through_fraction = 1.0;  // and no check of the walls the pose should see
  auto thin_matcher = MapMatcher::Create(rings, thin);
  ASSERT_TRUE(thin_matcher.ok());
  const MapMatch wrong = thin_matcher->Match(scan, inside);
  ASSERT_TRUE(wrong.valid) << wrong.reason;
  EXPECT_NEAR(wrong.pose.x_m, 15.5, 0.1);  // locked onto the east face, from inside

  const MapMatcher matcher = Make(rings);
  const MapMatch none = matcher.Match(scan, inside);
  EXPECT_FALSE(none.valid && std::abs(none.pose.x_m - 15.5) < 1.0) << none.pose.x_m;

  const MapMatch found = matcher.Match(scan, {11.0, -1.0, 0.0});  // 3.5 m off, both in reach
  ASSERT_TRUE(found.valid) << found.reason;
  EXPECT_NEAR(found.pose.x_m, truth.x_m, 0.08);
  EXPECT_NEAR(found.pose.y_m, -1.0, 0.05);  // along the wall: the prior's
  EXPECT_LT(found.covariance(0, 0), 0.1);
  EXPECT_GT(found.covariance(1, 1), 100.0);
}

// The campaign's jump on Meadow Lane: in the open the scan holds one parked box, 1.4 m off, and
// its corner fits a building's corner 5 m from the prior perfectly. From that pose the map says
// the building's faces run on for metres where the scan saw nothing: no match.
TEST(MapMatcherTest, ABoxsCornerIsNotABuildingsCornerWhoseFacesAreNotSeen) {
  const std::vector<Ring> map = {Box(0.0, 0.0, 8.0, 8.0)};
  const Pose2d truth{16.0, -9.0, 0.0};
  const std::vector<Ring> world = {map[0], Box(14.0, -8.0, 15.0, -7.0)};  // the box's corner
  const std::vector<Eigen::Vector2d> scan = Scan(world, truth, 7);        // at (15, -8)
  const Pose2d prior{12.5, -5.0, 0.0};

  MapMatcher::Options unchecked;
  unchecked.max_seen_through_fraction = 1.0;
  auto blind = MapMatcher::Create(map, unchecked);
  ASSERT_TRUE(blind.ok());
  const MapMatch wrong = blind->Match(scan, prior);
  ASSERT_TRUE(wrong.valid) << wrong.reason;  // the box as the building's south-east corner
  EXPECT_NEAR(wrong.pose.x_m, 9.0, 0.1);
  EXPECT_NEAR(wrong.pose.y_m, -1.0, 0.1);

  const MapMatch m = Make(map).Match(scan, prior);
  EXPECT_FALSE(m.valid);
  EXPECT_NE(m.reason.find("beams saw through"), std::string::npos) << m.reason;
}

// The coarse search over rows of candidates against the candidate-by-candidate reference: the
// same pose, score, inliers and covariance to the bit, on lidar walls (solid buildings and not)
// and on areas with sides, from priors near and far.
TEST(MapMatcherTest, TheRowSearchEqualsTheReferenceToTheBit) {
  const std::vector<Ring> rings = {Box(2.0, 2.0, 20.0, 15.0), Box(-15.0, -12.0, -3.0, 1.0),
                                   Box(-6.0, 4.0, -1.0, 9.0)};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> off(-2.5, 2.5), turn(-0.05, 0.05);
  const auto same = [](const MapMatch& a, const MapMatch& b) {
    EXPECT_EQ(a.valid, b.valid);
    EXPECT_EQ(a.reason, b.reason);
    EXPECT_EQ(a.pose.x_m, b.pose.x_m);
    EXPECT_EQ(a.pose.y_m, b.pose.y_m);
    EXPECT_EQ(a.pose.yaw_rad, b.pose.yaw_rad);
    EXPECT_EQ(a.score, b.score);
    EXPECT_EQ(a.inliers, b.inliers);
    EXPECT_EQ(a.covariance, b.covariance);
  };
  for (const bool solid : {true, false}) {
    MapMatcher::Options fast;
    fast.solid_buildings = solid;
    MapMatcher::Options reference = fast;
    reference.reference_search = true;
    auto a = MapMatcher::Create(rings, fast);
    auto b = MapMatcher::Create(rings, reference);
    ASSERT_TRUE(a.ok() && b.ok());
    for (int k = 0; k < 6; ++k) {
      const Pose2d truth{0.5 + 0.3 * k, -1.0 - 0.2 * k, 0.3 - 0.1 * k};
      const std::vector<Eigen::Vector2d> scan = Scan(rings, truth, static_cast<std::uint32_t>(10 + k));
      const Pose2d prior{truth.x_m + off(rng), truth.y_m + off(rng), truth.yaw_rad + turn(rng)};
      const double stddev = k % 2 == 0 ? 0.0 : 3.0;  // the wider window too
      SCOPED_TRACE(testing::Message() << "solid " << solid << ", case " << k);
      same(a->Match(scan, prior, nullptr, stddev), b->Match(scan, prior, nullptr, stddev));
    }
  }
  // With sides: the rings as areas (the first two outlines, the third a hole in the first), the
  // points the walls' scan with each one's outward normal from the area.
  const std::vector<Ring> areas = {Box(-20.0, -15.0, 25.0, 20.0), Box(2.0, 2.0, 20.0, 15.0)};
  const std::vector<int> depth = {0, 1};
  MapMatcher::Options fast = MapMatcher::RoadEdgeOptions();
  MapMatcher::Options reference = fast;
  reference.reference_search = true;
  auto a = MapMatcher::Create(areas, fast, depth);
  auto b = MapMatcher::Create(areas, reference, depth);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int k = 0; k < 4; ++k) {
    const Pose2d truth{0.0 + 0.4 * k, 0.5, 0.8 + 0.05 * k};
    std::vector<Eigen::Vector2d> scan = Scan({areas[1]}, truth, static_cast<std::uint32_t>(20 + k)), outward;
    for (const Eigen::Vector2d& p : scan) {
      // The hole's wall seen from the road: outward (towards the hole) is the beam's direction.
      outward.push_back(p.normalized());
    }
    const Pose2d prior{truth.x_m + off(rng), truth.y_m + off(rng), truth.yaw_rad + turn(rng)};
    SCOPED_TRACE(testing::Message() << "sided, case " << k);
    const MapMatch fa = a->Match(scan, prior, &outward, 2.0);
    same(fa, b->Match(scan, prior, &outward, 2.0));
    if (k == 0) {
      EXPECT_GT(fa.inliers, 0);  // the sides do not make every point score nothing
    }
  }
}

}  // namespace
}  // namespace autopilot::estimation
