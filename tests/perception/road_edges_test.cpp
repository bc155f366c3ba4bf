// The road's edges seen by the camera against the map's drivable-surface outline, on frames the
// simulator renders of the bundled campus: the ground-truth labels' edges and ENet's lie on the
// outline, and matching them corrects a prior that is off across the way.

#include "autopilot/perception/road_edges.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "autopilot/estimation/map_matcher.hpp"
#include "autopilot/mapping/drivable_edges.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/perception/road_segmenter.hpp"
#include "autopilot/sim/depth_render.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"
#include "rendered_camera.hpp"

namespace autopilot {
namespace {

struct Campus {
  sim::World world;
  mapping::DrivableEdges edges;
};

const Campus& TheCampus() {
  static const Campus campus = [] {
    auto site = sim::LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
    EXPECT_TRUE(site.ok());
    sim::World::Options o = sim::WorldOptionsFromSite(*site, 1);
    o.pedestrians = 0;
    auto w = sim::World::FromOsmFile(site->map_path, o);
    EXPECT_TRUE(w.ok()) << w.status().ToString();
    auto map = mapping::LoadOsmFile(site->map_path);
    EXPECT_TRUE(map.ok());
    mapping::DrivableEdges e = mapping::ExtractDrivableEdges(
        *map, {site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m}, site->way_width_m);
    return Campus{std::move(w).value(), std::move(e)};
  }();
  return campus;
}

// The Astra's 640x480 (f 570 px) binned by 4 or 2.
perception::PinholeCamera Astra(int bin) {
  perception::PinholeCamera c;
  c.width = 640 / bin;
  c.height = 480 / bin;
  c.fx_px = c.fy_px = 570.0 / bin;
  c.cx_px = 0.5 * (c.width - 1);
  c.cy_px = 0.5 * (c.height - 1);
  c.x_m = 0.2;
  c.z_m = 0.3;
  c.pitch_rad = 14.0 * M_PI / 180.0;
  return c;
}

// 320x240: at 160x120 a wide road's far edge gives too few points (~15 a frame) to match.
constexpr int kBin = 2;

struct Pose {
  double x, y, yaw;
};

sim::RgbdImage Frame(const perception::PinholeCamera& c, const Pose& base) {
  const sim::DepthCameraModel m = testing::SimModelOf(c);
  const double cy = std::cos(base.yaw), sy = std::sin(base.yaw);
  sim::RgbdImage img =
      sim::RenderRgbd(TheCampus().world,
                      {base.x + cy * c.x_m, base.y + sy * c.x_m, c.z_m, base.yaw, c.pitch_rad}, m);
  for (float& z : img.depth_m) {
    if (z < 0.6f || z > 8.0f) z = 0.0f;  // the Astra's range
  }
  return img;
}

double DistanceToOutline(const Eigen::Vector2d& p) {
  double best = 1e300;
  for (const auto& ring : TheCampus().edges.rings) {
    for (std::size_t i = 0; i < ring.size(); ++i) {
      const Eigen::Vector2d& a = ring[i];
      const Eigen::Vector2d& b = ring[(i + 1) % ring.size()];
      const Eigen::Vector2d ab = b - a;
      const double t = std::clamp((p - a).dot(ab) / std::max(1e-12, ab.squaredNorm()), 0.0, 1.0);
      best = std::min(best, (a + t * ab - p).norm());
    }
  }
  return best;
}

Eigen::Vector2d ToMap(const Pose& base, const Eigen::Vector2d& p) {
  const double c = std::cos(base.yaw), s = std::sin(base.yaw);
  return {base.x + c * p.x() - s * p.y(), base.y + s * p.x() + c * p.y()};
}

// Poses on the middle of footways and service roads of the campus, along them.
std::vector<Pose> Poses() {
  std::vector<Pose> out;
  const sim::World& w = TheCampus().world;
  for (const sim::DrivableSegment& s : w.drivable_segments()) {
    const double len = std::hypot(s.b.x_m - s.a.x_m, s.b.y_m - s.a.y_m);
    if (len < 15.0 || out.size() >= 8) continue;
    const double yaw = std::atan2(s.b.y_m - s.a.y_m, s.b.x_m - s.a.x_m);
    out.push_back({s.a.x_m + 0.2 * (s.b.x_m - s.a.x_m), s.a.y_m + 0.2 * (s.b.y_m - s.a.y_m), yaw});
  }
  return out;
}

TEST(DrivableEdgesTest, OutlineOfTheCampusSurface) {
  const mapping::DrivableEdges& e = TheCampus().edges;
  EXPECT_GT(e.ways, 10);
  EXPECT_FALSE(e.too_large);
  ASSERT_FALSE(e.rings.empty());
  // Across the middle of a way, the outline is half the way's width off its centreline.
  const sim::World& w = TheCampus().world;
  int checked = 0;
  for (const sim::DrivableSegment& s : w.drivable_segments()) {
    const double len = std::hypot(s.b.x_m - s.a.x_m, s.b.y_m - s.a.y_m);
    if (len < 10.0) continue;
    const Eigen::Vector2d mid(0.5 * (s.a.x_m + s.b.x_m), 0.5 * (s.a.y_m + s.b.y_m));
    const Eigen::Vector2d normal(-(s.b.y_m - s.a.y_m) / len, (s.b.x_m - s.a.x_m) / len);
    for (const double side : {-1.0, 1.0}) {
      const Eigen::Vector2d edge = mid + side * s.half_width_m * normal;
      // Another way may join here: only where the simulator's surface really ends.
      const Eigen::Vector2d beyond = edge + side * 0.2 * normal;
      if (w.IsDrivable(beyond.x(), beyond.y())) continue;
      EXPECT_LT(DistanceToOutline(edge), 0.1) << "at " << edge.transpose();
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

// The distances to the map's outline of the edges of `mask_of(frame)` over Poses(), sorted;
// prints the median and p90.
std::vector<double> EdgeDistances(
    const char* what,
    const std::function<std::vector<std::uint8_t>(const sim::RgbdImage&)>& mask_of) {
  const perception::PinholeCamera cam = Astra(kBin);
  std::vector<double> d;
  for (const Pose& p : Poses()) {
    const sim::RgbdImage img = Frame(cam, p);
    for (const Eigen::Vector2d& q :
         perception::FindRoadEdges(cam, mask_of(img), img.depth_m).points) {
      d.push_back(DistanceToOutline(ToMap(p, q)));
    }
  }
  std::sort(d.begin(), d.end());
  if (!d.empty()) {
    std::printf("%s edges: %zu points, median %.3f m, p90 %.3f m off the outline\n", what, d.size(),
                d[d.size() / 2], d[d.size() * 9 / 10]);
  }
  return d;
}

TEST(RoadEdgesTest, LabelEdgesLieOnTheMapsOutline) {
  const std::vector<double> d = EdgeDistances("label", [](const sim::RgbdImage& img) {
    std::vector<std::uint8_t> road(img.label.size());
    for (std::size_t i = 0; i < road.size(); ++i) road[i] = img.label[i] == 3 ? 1 : 0;
    return road;
  });
  ASSERT_GT(d.size(), 100U);
  // A boundary pixel's footprint on the ground: a few cm across, tens of cm along its ray.
  EXPECT_LT(d[d.size() / 2], 0.08);
  EXPECT_LT(d[d.size() * 9 / 10], 0.15);
}

perception::RoadSegmenter Segmenter() {
  perception::RoadSegmenter::Options o;
  o.model_path = std::string(AUTOPILOT_SOURCE_DIR) + "/models/enet_road.pt";
  o.input_width_px = 640 / kBin;
  o.input_height_px = 480 / kBin;
  o.intra_op_threads = 1;
  auto s = perception::RoadSegmenter::Create(o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(s).value();
}

TEST(RoadEdgesTest, SegmentedEdgesLieOnTheMapsOutline) {
  perception::RoadSegmenter seg = Segmenter();
  const std::vector<double> d = EdgeDistances("ENet", [&](const sim::RgbdImage& img) {
    auto mask = seg.Segment({img.width, img.height, img.rgb, 0});
    EXPECT_TRUE(mask.ok());
    return mask.ok() ? mask->mask : std::vector<std::uint8_t>{};
  });
  ASSERT_GT(d.size(), 100U);
  EXPECT_LT(d[d.size() / 2], 0.1);
  EXPECT_LT(d[d.size() * 9 / 10], 0.25);
}

estimation::MapMatcher RoadMatcher() {
  auto m = estimation::MapMatcher::Create(
      TheCampus().edges.rings, estimation::MapMatcher::RoadEdgeOptions(), TheCampus().edges.depth);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(m).value();
}

// ENet's road edges in the frame seen from `p`, as the segmentation task finds them.
perception::RoadEdgePoints SegmentedEdges(perception::RoadSegmenter& seg, const Pose& p) {
  const perception::PinholeCamera cam = Astra(kBin);
  const sim::RgbdImage img = Frame(cam, p);
  auto mask = seg.Segment({img.width, img.height, img.rgb, 0});
  EXPECT_TRUE(mask.ok());
  if (!mask.ok()) return {};
  return perception::FindRoadEdges(cam, mask->mask, img.depth_m, {0.6, 8.0, 0.06});
}

TEST(RoadEdgesTest, MatchingTheEdgesCorrectsAPriorOffAcrossTheWay) {
  perception::RoadSegmenter seg = Segmenter();
  const estimation::MapMatcher matcher = RoadMatcher();
  int valid = 0, corrected = 0;
  for (const Pose& p : Poses()) {
    const perception::RoadEdgePoints edges = SegmentedEdges(seg, p);
    // The prior 1.2 m to the left of the truth, 0.8 m ahead.
    const double c = std::cos(p.yaw), s = std::sin(p.yaw);
    const Pose prior{p.x + 0.8 * c - 1.2 * s, p.y + 0.8 * s + 1.2 * c, p.yaw};
    const estimation::MapMatch m =
        matcher.Match(edges.points, {prior.x, prior.y, prior.yaw}, &edges.outward);
    const double lateral_before = 1.2;
    const double lateral_after = std::abs(-s * (m.pose.x_m - p.x) + c * (m.pose.y_m - p.y));
    std::printf("pose (%.1f, %.1f): %zu edge points, %s, lateral error %.2f m -> %.2f m\n", p.x,
                p.y, edges.points.size(), m.valid ? "match" : m.reason.c_str(), lateral_before,
                m.valid ? lateral_after : lateral_before);
    if (!m.valid) continue;
    ++valid;
    if (lateral_after < 0.25) ++corrected;
  }
  EXPECT_GE(valid, 7);
  EXPECT_EQ(corrected, valid);
}

// A prior anywhere within 4 m across the way (the GNSS bias) never draws a match onto the wrong
// edge: which side of an edge the road is on rules out the mirror poses.
TEST(RoadEdgesTest, NoMatchLandsOnTheWrongEdge) {
  perception::RoadSegmenter seg = Segmenter();
  const estimation::MapMatcher matcher = RoadMatcher();
  int tries = 0, valid = 0, wrong = 0;
  for (const Pose& p : Poses()) {
    const perception::RoadEdgePoints edges = SegmentedEdges(seg, p);
    const double c = std::cos(p.yaw), s = std::sin(p.yaw);
    for (double off = -4.0; off <= 4.01; off += 1.0) {
      const estimation::MapMatch m =
          matcher.Match(edges.points, {p.x - off * s, p.y + off * c, p.yaw}, &edges.outward);
      ++tries;
      if (!m.valid) continue;
      ++valid;
      const double lateral = -s * (m.pose.x_m - p.x) + c * (m.pose.y_m - p.y);
      if (std::abs(lateral) > 0.5) {
        ++wrong;
        std::printf("pose (%.1f, %.1f) prior %+.0f m across: matched %.2f m across\n", p.x, p.y,
                    off, lateral);
      }
    }
  }
  std::printf("%d priors: %d matches, %d on a wrong edge\n", tries, valid, wrong);
  EXPECT_EQ(wrong, 0);
  EXPECT_GE(valid, tries / 2);
}

// Poses off the centreline of the campus's ways (0.6 of the half width, either side) and turned
// 15 deg towards that side: the surface's edge is in view within the layer's 4 m.
std::vector<Pose> OffCentrePoses() {
  std::vector<Pose> out;
  const sim::World& w = TheCampus().world;
  double side = 1.0;
  for (const sim::DrivableSegment& s : w.drivable_segments()) {
    const double len = std::hypot(s.b.x_m - s.a.x_m, s.b.y_m - s.a.y_m);
    if (len < 15.0 || out.size() >= 12) continue;
    const double yaw = std::atan2(s.b.y_m - s.a.y_m, s.b.x_m - s.a.x_m);
    const double off = side * 0.6 * s.half_width_m;
    out.push_back({s.a.x_m + 0.3 * (s.b.x_m - s.a.x_m) - off * std::sin(yaw),
                   s.a.y_m + 0.3 * (s.b.y_m - s.a.y_m) + off * std::cos(yaw),
                   yaw + side * 15.0 * M_PI / 180.0});
    side = -side;
  }
  return out;
}

// The not-road boundary (the costmap's camera layer) over OffCentrePoses(): how many points, and
// how many lie on open road (not at the surface's edge, not at an obstacle): those would block the
// way.
struct BoundaryCounts {
  int points = 0;
  int on_open_road = 0;
  int beyond_range = 0;
};

BoundaryCounts CountBoundary(
    const std::function<perception::RoadBoundaryPoints(const perception::PinholeCamera&,
                                                       const sim::RgbdImage&)>& boundary_of) {
  const perception::PinholeCamera cam = Astra(kBin);
  const sim::World& w = TheCampus().world;
  BoundaryCounts n;
  for (const Pose& p : OffCentrePoses()) {
    const sim::RgbdImage img = Frame(cam, p);
    const perception::RoadBoundaryPoints b = boundary_of(cam, img);
    EXPECT_EQ(b.points.size(), b.confidence.size());
    for (const Eigen::Vector2d& q : b.points) {
      ++n.points;
      if (std::hypot(q.x() - cam.x_m, q.y()) > 4.0 + 1e-6) ++n.beyond_range;
      const Eigen::Vector2d m = ToMap(p, q);
      const bool at_edge = DistanceToOutline(m) < 0.25;
      const bool at_obstacle = w.FootprintCollides(m.x(), m.y(), 0.0, 0.5, 0.5).collides;
      if (!at_edge && !at_obstacle && w.IsDrivable(m.x(), m.y())) ++n.on_open_road;
    }
  }
  return n;
}

TEST(RoadBoundaryTest, TheLabelsNotRoadBoundaryIsTheSurfacesEdgeOrAnObstacle) {
  const BoundaryCounts n = CountBoundary([](const auto& cam, const sim::RgbdImage& img) {
    std::vector<std::uint8_t> road(img.label.size());
    for (std::size_t i = 0; i < road.size(); ++i) road[i] = img.label[i] == 3 ? 1 : 0;
    return perception::FindRoadBoundary(cam, road, {}, img.depth_m);
  });
  std::printf("label boundary: %d points, %d on open road\n", n.points, n.on_open_road);
  EXPECT_GT(n.points, 200);
  EXPECT_EQ(n.on_open_road, 0);
  EXPECT_EQ(n.beyond_range, 0);
}

TEST(RoadBoundaryTest, ENetsNotRoadBoundaryIsTheSurfacesEdgeOrAnObstacle) {
  perception::RoadSegmenter seg = Segmenter();
  float min_confidence = 1.0f;
  const BoundaryCounts n = CountBoundary([&](const auto& cam, const sim::RgbdImage& img) {
    auto mask = seg.Segment({img.width, img.height, img.rgb, 0});
    EXPECT_TRUE(mask.ok());
    if (!mask.ok()) return perception::RoadBoundaryPoints{};
    perception::RoadBoundaryPoints b =
        perception::FindRoadBoundary(cam, mask->mask, mask->road_probability, img.depth_m);
    for (const float c : b.confidence) min_confidence = std::min(min_confidence, c);
    return b;
  });
  std::printf("ENet boundary: %d points, %d on open road, confidence >= %.2f\n", n.points,
              n.on_open_road, min_confidence);
  EXPECT_GT(n.points, 200);
  EXPECT_LE(n.on_open_road, n.points / 50);  // ENet's odd pixel: under 2 %
  EXPECT_GE(min_confidence, 0.7f);
}

TEST(RoadBoundaryTest, UnsureOrWrongSizedInputGivesNoPoints) {
  const perception::PinholeCamera cam = Astra(kBin);
  const std::size_t n = static_cast<std::size_t>(cam.width) * static_cast<std::size_t>(cam.height);
  const std::vector<std::uint8_t> grass(n, 0);  // nothing is road
  // Sure it is not road: a point in every second column, on the ground (no depth given).
  const auto sure = perception::FindRoadBoundary(cam, grass, {}, {});
  EXPECT_EQ(sure.points.size(), static_cast<std::size_t>(cam.width / 2));
  for (const Eigen::Vector2d& q : sure.points)
    EXPECT_NEAR(std::hypot(q.x() - cam.x_m, q.y()), 0.6, 0.1);  // the nearest row in range
  // Not sure (road probability 0.45: confidence 0.55 < 0.7): none.
  const std::vector<float> unsure(n, 0.45f);
  EXPECT_TRUE(perception::FindRoadBoundary(cam, grass, unsure, {}).points.empty());
  EXPECT_TRUE(perception::FindRoadBoundary(cam, std::vector<std::uint8_t>(n - 1, 0), {}, {})
                  .points.empty());
}

}  // namespace
}  // namespace autopilot
