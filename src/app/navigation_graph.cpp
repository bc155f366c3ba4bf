#include "navigation_graph.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <utility>
#include <vector>

#include "autopilot/control/path_follower.hpp"
#include "autopilot/costmap_t.hpp"
#include "autopilot/estimation/odom_frame.hpp"
#include "autopilot/mapping/costmap_message.hpp"
#include "autopilot/mapping/local_costmap.hpp"
#include "autopilot/mapping/osm_map.hpp"
#include "autopilot/mapping/places.hpp"
#include "autopilot/mapping/route_graph.hpp"
#include "autopilot/mapping/route_tool.hpp"
#include "autopilot/mapping/router.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/perception/depth_obstacles.hpp"
#include "autopilot/planning/arc_check.hpp"
#include "autopilot/planning/local_planner.hpp"
#include "autopilot/planning/mission.hpp"
#include "autopilot/planning/path_smoothing.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "depth_frame.hpp"
#include "mission_report.hpp"
#include "task_table.hpp"

namespace autopilot::app {
namespace {

using Vec2 = Eigen::Vector2d;

// The robot's IR rangers (front bumper; the simulator's and the robot's mounts), base_link.
constexpr mapping::IrReading kIrMounts[3] = {
    {0.0, 0.34, 0.12, 0.5, 0.08}, {0.0, 0.355, 0.0, 0.0, 0.08}, {0.0, 0.34, -0.12, -0.5, 0.08}};

// Uniform in [a, b) from the raw 64-bit output (the same on every standard library).
double Uniform(std::mt19937_64* rng, double a, double b) {
  return a + (b - a) * static_cast<double>((*rng)() >> 11) * 0x1.0p-53;
}

// Point and unit direction at arc length s along a polyline.
void AtArc(const std::vector<Vec2>& line, double s, Vec2* p, Vec2* dir) {
  *p = line.empty() ? Vec2::Zero() : line.front();
  *dir = Vec2::UnitX();
  for (std::size_t i = 1; i < line.size(); ++i) {
    const Vec2 d = line[i] - line[i - 1];
    const double len = d.norm();
    if (len <= 1e-9) continue;
    *dir = d / len;
    if (s <= len) {
      *p = line[i - 1] + *dir * s;
      return;
    }
    s -= len;
    *p = line[i];
  }
}

double Length(const std::vector<Vec2>& line) {
  double l = 0.0;
  for (std::size_t i = 1; i < line.size(); ++i) l += (line[i] - line[i - 1]).norm();
  return l;
}

double SegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double n = ab.squaredNorm();
  const double t = n > 0 ? std::clamp((p - a).dot(ab) / n, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

bool SegmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const auto cross = [](const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); };
  const double d1 = cross(b - a, c - a);
  const double d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c);
  const double d4 = cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}

bool InsideRing(const Vec2& p, const std::vector<Vec2>& ring) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    if ((ring[i].y() > p.y()) != (ring[j].y() > p.y()) &&
        p.x() < (ring[j].x() - ring[i].x()) * (p.y() - ring[i].y()) / (ring[j].y() - ring[i].y()) +
                    ring[i].x()) {
      in = !in;
    }
  }
  return in;
}

// Distance between two closed polygons; 0 when they touch or overlap.
double RingDistance(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  if (InsideRing(a[0], b) || InsideRing(b[0], a)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Vec2& p = a[i];
    const Vec2& q = a[(i + 1) % a.size()];
    for (std::size_t j = 0; j < b.size(); ++j) {
      const Vec2& r = b[j];
      const Vec2& s = b[(j + 1) % b.size()];
      if (SegmentsCross(p, q, r, s)) return 0.0;
      best = std::min({best, SegmentDistance(p, r, s), SegmentDistance(q, r, s),
                       SegmentDistance(r, p, q), SegmentDistance(s, p, q)});
    }
  }
  return best;
}

struct SolidBox {
  std::vector<Vec2> ring;
  Vec2 lo, hi;
};

// The scoring copy of the simulated world: least clearance of the footprint to everything solid.
class Clearance {
 public:
  Clearance(sim::World world, const sim::VehicleOptions& v) : world_(std::move(world)), v_(v) {
    for (const sim::Solid& s : world_.solids()) {
      SolidBox b;
      b.lo = Vec2::Constant(std::numeric_limits<double>::infinity());
      b.hi = -b.lo;
      for (const sim::Point2& p : s.ring) {
        b.ring.emplace_back(p.x_m, p.y_m);
        b.lo = b.lo.cwiseMin(b.ring.back());
        b.hi = b.hi.cwiseMax(b.ring.back());
      }
      solids_.push_back(std::move(b));
    }
  }

  // Footprint at the truth pose, the pedestrians at time t_s; capped at kRange.
  // With yielding pedestrians the copy gives way to the truth pose as the simulator's do (at
  // 10 Hz instead of 100 Hz, so its pedestrians may drift from the simulator's a little).
  double At(double x, double y, double yaw, double t_s, bool yielding, double margin_m,
            double pass_margin_m) {
    const Vec2 u(std::cos(yaw), std::sin(yaw));
    const Vec2 n(-u.y(), u.x());
    const Vec2 c = Vec2(x, y) + u * (0.5 * v_.length_m - v_.rear_overhang_m);
    if (yielding) {
      sim::Circle k;
      k.centre = {c.x(), c.y()};
      const double circumscribed = 0.5 * std::hypot(v_.length_m, v_.width_m);
      k.radius_m = circumscribed + margin_m;
      world_.SetKeepOut(k, pass_margin_m > 0.0 ? circumscribed + pass_margin_m : 0.0);
    }
    if (t_s > world_.time_s()) world_.Step(t_s - world_.time_s());
    const double hl = 0.5 * v_.length_m;
    const double hw = 0.5 * v_.width_m;
    const std::vector<Vec2> fp = {c + u * hl + n * hw, c - u * hl + n * hw, c - u * hl - n * hw,
                                  c + u * hl - n * hw};
    constexpr double kRange = 5.0;
    double best = kRange;
    for (const SolidBox& b : solids_) {
      if (c.x() < b.lo.x() - kRange || c.x() > b.hi.x() + kRange || c.y() < b.lo.y() - kRange ||
          c.y() > b.hi.y() + kRange) {
        continue;
      }
      best = std::min(best, RingDistance(fp, b.ring));
    }
    const auto circle = [&](const sim::Circle& k) {
      const Vec2 p(k.centre.x_m, k.centre.y_m);
      if ((p - c).norm() > kRange + 1.0) return;
      double d = InsideRing(p, fp) ? 0.0 : std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < fp.size(); ++i)
        d = std::min(d, SegmentDistance(p, fp[i], fp[(i + 1) % fp.size()]));
      best = std::min(best, std::max(0.0, d - k.radius_m));
    };
    for (const sim::Circle& k : world_.bins()) circle(k);
    for (const sim::Circle& k : world_.pedestrians()) circle(k);
    return best;
  }
  const sim::World& world() const { return world_; }

 private:
  sim::World world_;
  sim::VehicleOptions v_;
  std::vector<SolidBox> solids_;
};

// Wall-clock execution times of a task's steps, for the figures printed at the end (stderr
// only: the log stays a function of the seed).
struct StepTimes {
  std::vector<double> us;
  template <class F>
  void Time(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    us.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::string Summary(const char* name) {
    if (us.empty()) return std::string(name) + ": no steps";
    std::vector<double> v = us;
    std::sort(v.begin(), v.end());
    const auto q = [&](double p) {
      return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
    };
    char b[160];
    std::snprintf(b, sizeof(b), "%s: %zu steps, exec p50 %.0f us, p99 %.0f us, max %.0f us", name,
                  v.size(), q(0.5), q(0.99), v.back());
    return b;
  }
};

struct TimedPose {
  core::TimeUs t_us = 0;
  mapping::Pose2d pose;
};

struct RoutingParts {
  mapping::OsmMap map;
  std::unique_ptr<mapping::RouteGraph> graph;
  std::optional<mapping::Router> router;
  std::optional<mapping::PlaceIndex> places;
};

core::StatusOr<std::unique_ptr<RoutingParts>> LoadRouting(const std::string& site_path) {
  auto site = sim::LoadSite(site_path);
  if (!site.ok()) return site.status();
  auto r = std::make_unique<RoutingParts>();
  auto map = mapping::LoadOsmFile(site->map_path);
  if (!map.ok()) return map.status();
  r->map = std::move(map).value();
  const mapping::GeoOrigin origin{site->origin.lat_deg, site->origin.lon_deg, site->origin.alt_m};
  auto graph = mapping::RouteGraph::Build(r->map, mapping::RouteProfile{}, origin);
  if (!graph.ok()) return graph.status();
  r->graph = std::make_unique<mapping::RouteGraph>(std::move(graph).value());
  auto router = mapping::Router::Create(*r->graph, mapping::Router::Options{});
  if (!router.ok()) return router.status();
  r->router.emplace(std::move(router).value());
  auto places = mapping::PlaceIndex::Build(r->map, mapping::PlaceIndex::Options{});
  if (!places.ok()) return places.status();
  r->places.emplace(std::move(places).value());
  return r;
}

// "lat,lon" or a place's anchor.
core::StatusOr<std::pair<double, double>> ResolveGoal(const mapping::PlaceIndex& places,
                                                      const std::string& goal) {
  if (const auto ll = mapping::ParseLatLon(goal)) {
    if (!(std::abs(ll->first) <= 90.0 && std::abs(ll->second) <= 180.0))
      return core::InvalidArgumentError("goal '" + goal + "': latitude or longitude out of range");
    return *ll;
  }
  auto p = places.Resolve(goal);
  if (!p.ok()) return p.status();
  return std::pair<double, double>{(*p)->lat_deg, (*p)->lon_deg};
}

std::vector<Vec2> RouteXy(const mapping::Route& route) {
  std::vector<Vec2> xy;
  for (const auto& w : route.waypoints) {
    if (xy.empty() || (Vec2(w.x_m, w.y_m) - xy.back()).norm() > 1e-3) xy.emplace_back(w.x_m, w.y_m);
  }
  return xy;
}

// base_link in the odom frame (continuous; the costmap, local plan and control) and in the map
// frame (GNSS-fused; the route and the goal), from one estimate.
mapping::Pose2d OdomPose(const autopilot::pose_estimate_t& e) {
  return {e.odom_x_m, e.odom_y_m, e.odom_yaw_rad};
}
estimation::OdomPose AsOdomPose(const mapping::Pose2d& p) { return {p.x_m, p.y_m, p.yaw_rad}; }

// The camera's points on the ground (base_link x, y of point i by `base_xy(i)`) in the odom
// frame, with the odom pose `at` of their frame.
template <class BaseXy>
std::vector<Eigen::Vector2d> BaseToOdom(const mapping::Pose2d& at, std::size_t n, BaseXy base_xy) {
  const double c = std::cos(at.yaw_rad), s = std::sin(at.yaw_rad);
  std::vector<Eigen::Vector2d> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto [x, y] = base_xy(i);
    out.emplace_back(at.x_m + c * x - s * y, at.y_m + s * x + c * y);
  }
  return out;
}

// A map-frame point into the odom frame of the same estimate.
Vec2 MapToOdom(const autopilot::pose_estimate_t& e, const Vec2& p) {
  const estimation::Point2 q =
      estimation::TransferPoint({e.x_m, e.y_m, e.yaw_rad}, AsOdomPose(OdomPose(e)), {p.x(), p.y()});
  return {q.x_m, q.y_m};
}

// Map-frame points into the odom frame of the same estimate.
std::vector<Vec2> MapToOdom(const autopilot::pose_estimate_t& e, const std::vector<Vec2>& pts) {
  std::vector<Vec2> out;
  out.reserve(pts.size());
  for (const Vec2& p : pts) out.push_back(MapToOdom(e, p));
  return out;
}

template <class T>
core::LatestChannel<T>* Logged(core::ChannelRegistry* reg, const char* name) {
  return &reg->AddLatest<T>(ChannelSpecOf(name), telemetry::LcmEncoder<T>());
}

}  // namespace

struct NavigationGraph::Impl {
  NavigationConfig config;
  NavigationLaunch launch;
  std::function<void()> finished_callback;
  std::unique_ptr<RoutingParts> routing;
  std::optional<mapping::LocalCostmap> costmap;
  std::optional<planning::LocalPlanner> planner;
  std::optional<control::PathFollower> follower;
  std::optional<planning::Mission> mission;
  std::optional<Clearance> clearance;
  sim::VehicleOptions vehicle;
  bool pedestrians_yield = false;
  double yield_margin_m = 0.4;
  double pass_margin_m = 0.0;

  const core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  const core::LatestChannel<autopilot::scan_t>* scan = nullptr;
  const core::LatestChannel<autopilot::mega_state_t>* mega = nullptr;
  const core::LatestChannel<autopilot::safety_status_t>* safety = nullptr;
  const core::LatestChannel<autopilot::sim_truth_t>* truth = nullptr;
  const core::LatestChannel<DepthFrame>* depth = nullptr;  // camera.depth
  std::optional<perception::DepthObstacles> depth_obstacles;
  std::int64_t depth_seq = -1;
  std::int64_t depth_frames = 0, depth_points = 0;
  const core::LatestChannel<RoadBoundary>* road_boundary = nullptr;  // camera.road_obstacles
  std::int64_t road_boundary_seq = -1;
  std::int64_t road_boundaries = 0, road_boundary_points = 0;
  core::LatestChannel<autopilot::drive_command_t>* control = nullptr;
  core::LatestChannel<autopilot::costmap_t>* costmap_out = nullptr;

  // Shared between the tasks.
  std::mutex mu;
  std::shared_ptr<const mapping::Costmap2d> latest_costmap;
  // What is on the arc ahead, per costmap: where it is along the odometer (odometer_m + the
  // arc's free distance) and how fast it closes in (a walker coming towards the car).
  std::uint64_t costmap_seq = 0;      // counts the costmaps (under mu)
  std::uint64_t arc_costmap_seq = 0;  // the one the arc was last tracked on
  double arc_steering_rad = 0.0;      // the steering it was tracked with
  double arc_obstacle_at_m = -1.0;    // < 0: nothing on the arc
  core::TimeUs arc_obstacle_t_us = 0;
  double arc_closing_mps = 0.0;
  // The newest scan's forward clearance and the closing speed of what it sees (controller).
  std::int64_t proximity_seq = -1;
  std::vector<Eigen::Vector2d> proximity_points;  // the scan in base_link
  double scan_clearance_m = std::numeric_limits<double>::infinity();
  core::TimeUs scan_clearance_t_us = 0;
  double scan_closing_mps = 0.0;
  std::deque<TimedPose> pose_history;  // the controller's odom poses, for scan times
  bool driving = false;
  std::vector<Vec2> route;  // the route being driven, map frame
  double route_length_m = 0.0;
  std::uint64_t route_id = 0;
  bool new_plan = false;
  std::vector<Vec2> plan;  // odom frame
  bool plan_reaches_goal = false;
  double plan_free_m = std::numeric_limits<double>::infinity();
  double plan_odometer_m = 0.0;
  double odometer_m = 0.0;
  core::TimeUs blocked_since_us = -1;
  core::TimeUs touching_since_us = -1;  // the last backup for a touching footprint
  core::TimeUs touching_first_us = -1;  // the plans have found the footprint touching since
  double touching_side = 1.0;           // the next such backup's steering side
  std::int64_t touching_plans = 0;
  double blocked_at_s_m = -1.0;
  bool blocked_pending = false;
  bool arrived_pending = false;
  double progress_s_m = 0.0;     // route arc length of the robot's projection (last plan)
  bool mission_started = false;  // the goal went in
  double align_driven_m = 0.0;

  std::optional<std::string> pending_goal;  // RequestGoal's, under mu
  bool awaiting_goal = false;               // served, no goal yet: the car holds still
  // Mission task only.
  std::string current_goal;  // "" while idle between operator goals
  std::optional<std::pair<double, double>> goal_latlon;
  std::string goal_error;
  bool goal_sent = false;
  bool done = false;
  core::TimeUs start_us = -1;
  core::TimeUs refused_since_us = -1;
  MissionSummary summary;
  std::int64_t scan_seq = -1;
  std::int64_t truth_seq = -1;
  std::optional<autopilot::sim_truth_t> last_truth;
  bool last_collided = false;
  std::vector<Vec2> first_route;
  MissionTrace trace;
  // Controller task only.
  core::TimeUs last_control_us = -1;
  std::optional<Vec2> last_pose_xy;
  std::string last_limit;
  double last_steering_rad = 0.0;
  // Recovery: the swept arc has held the car this long (-1: it has not); backing up since this
  // odometer reading (-1: not backing up), with this steering.
  core::TimeUs arc_held_since_us = -1;
  double backup_from_m = -1.0;
  double backup_steering_rad = 0.0;
  int backups = 0;
  std::int64_t ir_holds_count = 0;  // controller steps whose forward command the IR guard held
  StepTimes costmap_times, planner_times, controller_times, mission_times;
  // Planner task statistics.
  int plans = 0, slid = 0, ompl = 0, blocked = 0, plan_errors = 0;

  std::optional<autopilot::pose_estimate_t> Estimate(core::TimeUs now_us) const {
    const auto e = pose->Latest();
    if (!e || !e->header.valid) return std::nullopt;
    if (now_us - e->header.publish_time_us > core::FromSeconds(0.2)) return std::nullopt;
    return e->payload;
  }

  // The odom pose nearest t_us among the controller's last second of them; `fallback` if none.
  mapping::Pose2d OdomPoseAt(core::TimeUs t_us, const mapping::Pose2d& fallback) {
    std::lock_guard<std::mutex> lock(mu);
    mapping::Pose2d at = fallback;
    core::TimeUs best = std::numeric_limits<core::TimeUs>::max();
    for (const TimedPose& p : pose_history) {
      const core::TimeUs d = std::abs(p.t_us - t_us);
      if (d < best) {
        best = d;
        at = p.pose;
      }
    }
    return at;
  }
  void CostmapStep(core::TaskContext& ctx);
  void PlannerStep(core::TaskContext& ctx);
  void ControllerStep(core::TaskContext& ctx);
  void TrackArcObstacle(core::TimeUs now_us, double arc_free_m);
  double ProximityClearance(core::TimeUs now_us, const planning::PathPose& odom, double speed_mps);
  double NearestIrM() const;
  void AlignStep(double dt_s, autopilot::drive_command_t* cmd);
  void BackupStep(core::TimeUs now_us, const planning::PathPose& odom,
                  autopilot::drive_command_t* cmd);
  void StartBackup(core::TimeUs now_us, double steering_rad, const std::string& why);
  void MissionStep(core::TaskContext& ctx);
  void StartMission(const std::string& goal, core::TimeUs now_us);
  void Act(const planning::MissionOutput& out, core::TimeUs now_us);
  bool Route(core::TimeUs now_us, std::string* why);
  void Finish(bool arrived, const std::string& reason, core::TimeUs now_us);
  void Score(core::TimeUs now_us);
};

void NavigationGraph::Impl::CostmapStep(core::TaskContext& ctx) {
  const auto e = Estimate(ctx.now_us);
  if (!e) return;
  const mapping::Pose2d base = OdomPose(*e);
  costmap->Follow(base.x_m, base.y_m);
  if (const auto s = scan->Latest(); s && s->header.seq != scan_seq) {
    scan_seq = s->header.seq;
    if (s->header.valid) {
      const mapping::Pose2d at = OdomPoseAt(s->header.sample_time_us, base);
      mapping::LidarScan ls;
      ls.angles_rad = s->payload.angle_rad;
      ls.ranges_m = s->payload.range_m;
      const std::size_t n = std::min(ls.angles_rad.size(), ls.ranges_m.size());
      ls.angles_rad.resize(n);
      ls.ranges_m.resize(n);
      mapping::SensorPose2d sensor;
      sensor.x_m = at.x_m + config.lidar_x_m * std::cos(at.yaw_rad);
      sensor.y_m = at.y_m + config.lidar_x_m * std::sin(at.yaw_rad);
      sensor.yaw_rad = at.yaw_rad;
      (void)costmap->InsertScan(ls, sensor);
    }
  }
  // The depth camera's obstacles (a kerb, a low box: below the lidar's plane) as points that
  // live camera.obstacle_memory_s in the costmap, placed with the odom pose of their frame.
  if (const auto f = depth ? depth->Latest() : nullptr; f && f->header.seq != depth_seq) {
    depth_seq = f->header.seq;
    const perception::DepthObstacleResult r = depth_obstacles->Detect(f->payload.depth_m);
    const auto& base_pts = r.obstacle_points_base;
    const std::vector<Eigen::Vector2d> pts = BaseToOdom(
        OdomPoseAt(f->payload.time_us, base), base_pts.size(),
        [&](std::size_t i) { return std::pair<double, double>(base_pts[i].x(), base_pts[i].y()); });
    costmap->AddObstaclePoints(pts, f->payload.time_us);
    ++depth_frames;
    depth_points += static_cast<std::int64_t>(pts.size());
  }
  // The segmentation's not-road boundary, the same way (its frame's odom pose, the same memory).
  if (const auto b = road_boundary ? road_boundary->Latest() : nullptr;
      b && b->header.seq != road_boundary_seq) {
    road_boundary_seq = b->header.seq;
    const RoadBoundary& rb = b->payload;
    const std::vector<Eigen::Vector2d> pts =
        BaseToOdom(OdomPoseAt(rb.time_us, base), rb.x_m.size(),
                   [&](std::size_t i) { return std::pair<double, double>(rb.x_m[i], rb.y_m[i]); });
    costmap->AddObstaclePoints(pts, b->payload.time_us);
    ++road_boundaries;
    road_boundary_points += static_cast<std::int64_t>(pts.size());
  }
  if (const auto m = mega->Latest(); m && m->header.valid) {
    for (int i = 0; i < 3; ++i) {
      mapping::IrReading r = kIrMounts[i];
      const double v = m->payload.ir_range_m[i];
      r.range_m = v < 0 ? std::numeric_limits<double>::infinity() : v;
      (void)costmap->InsertIr(r, base);
    }
  }
  auto grid = std::make_shared<const mapping::Costmap2d>(costmap->Project(ctx.now_us));
  autopilot::header_t header{};
  header.sample_time_us = ctx.now_us;
  autopilot::costmap_t msg{};
  mapping::FillCostmapMessage(*grid, header, &msg);
  const bool valid = msg.num_cells > 0;
  costmap_out->Publish(ctx.now_us, std::move(msg), valid);
  std::lock_guard<std::mutex> lock(mu);
  latest_costmap = std::move(grid);
  ++costmap_seq;
}

void NavigationGraph::Impl::PlannerStep(core::TaskContext& ctx) {
  std::vector<Vec2> r;
  std::shared_ptr<const mapping::Costmap2d> grid;
  double length = 0.0;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (!driving) return;
    r = route;
    grid = latest_costmap;
    length = route_length_m;
  }
  const auto e = Estimate(ctx.now_us);
  if (!e || !grid || r.size() < 2) return;
  // The costmap and the plan are in the odom frame: the route comes in through this estimate's
  // map -> odom transform, so a GNSS correction moves the route, never the obstacles.
  auto plan_or =
      planner->Plan(MapToOdom(*e, r), {e->odom_x_m, e->odom_y_m, e->odom_yaw_rad}, *grid);
  std::lock_guard<std::mutex> lock(mu);
  if (!plan_or.ok()) {
    ++plan_errors;
    return;
  }
  const planning::LocalPlan& p = *plan_or;
  ++plans;
  progress_s_m = p.route_start_s_m;
  // The goal itself against an obstacle (a door on a building's outline, a parked car on the
  // delivery point): the delivery stops in front of it, the route is cut there.
  constexpr double kGoalZoneM = 3.0;
  constexpr double kStopShortM = 0.6;
  if (p.status == planning::LocalPlanStatus::kBlocked && p.blocked_at_s_m >= 0 &&
      p.blocked_at_s_m > length - kGoalZoneM &&
      p.blocked_at_s_m - kStopShortM > p.route_start_s_m + 0.3) {
    const double end_s = p.blocked_at_s_m - kStopShortM;
    Vec2 end, dir;
    AtArc(route, end_s, &end, &dir);
    std::vector<Vec2> cut;
    double s = 0.0;
    for (std::size_t i = 0; i < route.size(); ++i) {
      if (i > 0) s += (route[i] - route[i - 1]).norm();
      if (s >= end_s) break;
      cut.push_back(route[i]);
    }
    cut.push_back(end);
    std::fprintf(stderr,
                 "navigation: t=%.1f s the goal is against an obstacle: stopping %.1f m "
                 "short, at (%.2f, %.2f)\n",
                 core::ToSeconds(ctx.now_us), length - end_s, end.x(), end.y());
    route = std::move(cut);
    route_length_m = Length(route);
    if (!trace.routes.empty()) trace.routes.back() = route;
    blocked_since_us = -1;
    return;
  }
  // Something stands against the car (a walker who stepped close, a box it brushed): no edge of
  // the route is to blame, and a re-route would not move it. The car backs away from it (the
  // follower's backup, while the rear is free) every kTouchRetryS while it lasts, steering the
  // other way each time, and waits; still touching after kTouchGiveUpS (wedged), the plans
  // count as blocked, which re-routes and in the end fails the mission.
  constexpr double kTouchRetryS = 3.0;
  constexpr double kTouchGiveUpS = 30.0;
  const bool touching = p.status == planning::LocalPlanStatus::kBlocked && p.touching;
  if (!touching) {
    touching_first_us = -1;
    touching_since_us = -1;
  } else if (touching_first_us < 0) {
    touching_first_us = ctx.now_us;
    touching_side = last_steering_rad > 0.0 ? -1.0 : 1.0;
  }
  if (touching && ctx.now_us - touching_first_us < core::FromSeconds(kTouchGiveUpS)) {
    ++blocked;
    ++touching_plans;
    plan.clear();
    new_plan = true;
    plan_free_m = 0.0;
    blocked_since_us = -1;
    if (touching_since_us < 0 ||
        ctx.now_us - touching_since_us >= core::FromSeconds(kTouchRetryS)) {
      touching_since_us = ctx.now_us;
      if (backup_from_m < 0.0) {
        StartBackup(ctx.now_us, touching_side * follower->options().max_steering_rad, p.reason);
        touching_side = -touching_side;
      }
    }
    return;
  }
  if (p.status == planning::LocalPlanStatus::kBlocked) {
    ++blocked;
    if (blocked_since_us < 0) {
      blocked_since_us = ctx.now_us;
      std::fprintf(stderr, "navigation: t=%.1f s local plan blocked at s=%.1f m: %s\n",
                   core::ToSeconds(ctx.now_us), p.blocked_at_s_m, p.reason.c_str());
    }
    plan.clear();
    new_plan = true;
    plan_free_m = 0.0;
    if (ctx.now_us - blocked_since_us >= core::FromSeconds(config.blocked_confirm_s) &&
        !blocked_pending) {
      blocked_pending = true;
      blocked_at_s_m = p.blocked_at_s_m >= 0 ? p.blocked_at_s_m : p.route_start_s_m;
    }
    return;
  }
  blocked_since_us = -1;
  if (p.status == planning::LocalPlanStatus::kSlid) ++slid;
  if (p.status == planning::LocalPlanStatus::kOmpl) ++ompl;
  if (p.status != planning::LocalPlanStatus::kFollowRoute) {
    const Vec2 here(e->x_m, e->y_m);
    if (trace.avoided.empty() || (trace.avoided.back() - here).norm() > 0.5)
      trace.avoided.push_back(here);
  }
  plan.clear();
  for (const auto& w : p.waypoints) plan.emplace_back(w.x_m, w.y_m);
  plan_reaches_goal = p.route_start_s_m + planner->options().look_ahead_m >= length - 1e-3;
  plan_free_m = p.free_distance_m;
  plan_odometer_m = odometer_m;
  new_plan = true;
}

// Before the mission: an estimator that has a position but waits for motion to learn its
// heading gets it, straight ahead at kAlignSpeedMps while the scan shows the way clear (the
// footprint's corridor, sensor frame), for at most kAlignMaxM; otherwise the car holds still.
void NavigationGraph::Impl::AlignStep(double dt_s, autopilot::drive_command_t* cmd) {
  constexpr double kAlignSpeedMps = 0.5;
  constexpr double kAlignMaxM = 10.0;
  cmd->reason = "waiting for a converged estimate";
  const auto raw = pose->Latest();
  const auto sv = safety->Latest();
  if (!raw || raw->header.valid || !sv || !sv->payload.drive_allowed) return;
  if (raw->payload.status.find("no heading") == std::string::npos) return;
  align_driven_m += std::abs(raw->payload.speed_mps) * dt_s;
  if (align_driven_m > kAlignMaxM) return;
  double ahead_m = std::numeric_limits<double>::infinity();
  double nearest_m = std::numeric_limits<double>::infinity();
  if (const auto sc = scan->Latest(); sc && sc->header.valid) {
    const auto& a = sc->payload.angle_rad;
    const auto& r = sc->payload.range_m;
    for (std::size_t i = 0; i < std::min(a.size(), r.size()); ++i) {
      if (!(r[i] > 0.12f)) continue;
      const double x = r[i] * std::cos(a[i]);
      const double y = r[i] * std::sin(a[i]);
      if (x > 0.0 && std::abs(y) < 0.5 * vehicle.width_m + 0.3) ahead_m = std::min(ahead_m, x);
      nearest_m = std::min(nearest_m, static_cast<double>(r[i]));
    }
  }
  if (ahead_m < 2.5 || nearest_m < 0.6) {  // also someone close beside the car
    cmd->reason = "heading alignment: way ahead not clear";
    return;
  }
  if (NearestIrM() < config.ir_guard_m) {
    cmd->reason = "heading alignment: IR guard";
    return;
  }
  cmd->speed_mps = static_cast<float>(kAlignSpeedMps);
  cmd->reason = "heading alignment: straight ahead";
}

// Starts a backup (BackupStep drives it) from here with this steering, and says why.
void NavigationGraph::Impl::StartBackup(core::TimeUs now_us, double steering_rad,
                                        const std::string& why) {
  backup_from_m = odometer_m;
  backup_steering_rad = steering_rad;
  ++backups;
  std::fprintf(stderr, "navigation: t=%.1f s %s: backing up\n", core::ToSeconds(now_us),
               why.c_str());
}

// Backing up (recovery): slowly, steering the other way, while the rear's arc is clear, for at
// most kBackupM; then the follower takes over again from a standstill.
void NavigationGraph::Impl::BackupStep(core::TimeUs now_us, const planning::PathPose& odom,
                                       autopilot::drive_command_t* cmd) {
  constexpr double kBackupM = 0.6;
  constexpr double kBackupSpeedMps = 0.25;
  const double wheelbase = follower->options().wheelbase_m;
  const double done_m = odometer_m - backup_from_m;
  double rear_free = 0.0;
  if (latest_costmap) {
    rear_free = planning::ArcFreeDistance(*latest_costmap, odom,
                                          std::tan(backup_steering_rad) / wheelbase, 0.5, false);
  }
  if (done_m >= kBackupM || rear_free < 0.3) {
    std::fprintf(stderr, "navigation: t=%.1f s backed up %.2f m%s\n", core::ToSeconds(now_us),
                 done_m, done_m >= kBackupM ? "" : " (the rear is blocked)");
    backup_from_m = -1.0;
    follower->SetPath(plan);
    cmd->reason = "backed up";
  } else {
    cmd->speed_mps = static_cast<float>(-kBackupSpeedMps);
    cmd->steering_rad = static_cast<float>(backup_steering_rad);
    cmd->reason = "backing up: swept arc blocked";
  }
  last_limit = cmd->reason;
  last_steering_rad = 0.0;
  control->Publish(now_us, std::move(*cmd));
}

void NavigationGraph::Impl::ControllerStep(core::TaskContext& ctx) {
  const double dt = last_control_us < 0 ? 0.02 : core::ToSeconds(ctx.now_us - last_control_us);
  last_control_us = ctx.now_us;
  const auto e = Estimate(ctx.now_us);
  autopilot::drive_command_t cmd{};
  cmd.enabled = true;  // a held zero keeps the firmware's command watchdog fed
  std::lock_guard<std::mutex> lock(mu);
  if (e) {
    const Vec2 here(e->odom_x_m, e->odom_y_m);
    if (last_pose_xy) odometer_m += (here - *last_pose_xy).norm();
    last_pose_xy = here;
    pose_history.push_back({e->header.sample_time_us, OdomPose(*e)});
    while (pose_history.size() > 60) pose_history.pop_front();
  }
  if (awaiting_goal) {
    cmd.reason = "waiting for a goal from the operator";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!mission_started && !done) {
    AlignStep(dt, &cmd);
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!driving || done) {
    cmd.reason = done ? "mission ended" : "no mission driving";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (!e) {
    cmd.reason = "no converged estimate";
    control->Publish(ctx.now_us, std::move(cmd));
    return;
  }
  if (new_plan) {
    follower->SetPath(plan);
    new_plan = false;
  }
  const planning::PathPose odom{e->odom_x_m, e->odom_y_m, e->odom_yaw_rad};
  if (backup_from_m >= 0.0) {
    BackupStep(ctx.now_us, odom, &cmd);
    return;
  }
  control::FollowerState st{odom.x_m, odom.y_m, odom.yaw_rad, e->speed_mps};
  control::FollowerObstacle ob;
  ob.distance_m = std::max(0.0, plan_free_m - (odometer_m - plan_odometer_m));
  // The arc the car is steering now, checked against the costmap over its braking distance: a
  // car cutting a corner or turning onto its plan brakes before it touches anything.
  // It is checked over the braking distance plus what the car and a walker coming towards it
  // close in min_ttc_s, so that the time-to-collision limit sees a pedestrian the local plan
  // slides past before the car has turned away from them.
  const control::PathFollower::Options& fo = follower->options();
  constexpr double kWalkerSpeedMps = 1.0;
  const double v = std::max(std::abs(static_cast<double>(e->speed_mps)), 0.3);
  const double check_m = fo.stop_distance_m + v * v / (2.0 * fo.comfort_decel_mps2) + 0.4 +
                         (v + kWalkerSpeedMps) * fo.min_ttc_s;
  double arc_free_m = std::numeric_limits<double>::infinity();
  if (latest_costmap) {
    const double kappa = std::tan(last_steering_rad) / fo.wheelbase_m;
    const double d = planning::ArcFreeDistance(*latest_costmap, odom, kappa, check_m, true);
    if (d < check_m) arc_free_m = d;
    if (costmap_seq != arc_costmap_seq) {
      arc_costmap_seq = costmap_seq;
      TrackArcObstacle(ctx.now_us, arc_free_m);
    }
  }
  if (!std::isfinite(arc_free_m)) arc_closing_mps = 0.0;
  ob.distance_m = std::min(ob.distance_m, arc_free_m);
  ob.closing_speed_mps = arc_closing_mps;
  if (fo.slow_clearance_m > 0.0)
    ob.clearance_m = ProximityClearance(ctx.now_us, odom, e->speed_mps);
  const control::FollowerOutput out = follower->Update(st, ob, dt > 0 ? dt : 0.02);
  cmd.speed_mps = static_cast<float>(out.speed_mps);
  cmd.steering_rad = static_cast<float>(out.steering_rad);
  cmd.reason = arc_free_m < check_m && out.speed_mps < 0.05 ? "swept arc blocked" : out.limit;
  // The firmware latches a stop, which only an operator's resume releases, when an IR ranger
  // reads nearer than its ir_stop_mm while the command is forward at all (someone beside the
  // front corner the swept arc passes): forward is held at 0 while one reads nearer than
  // ir_guard_m, and the hold backs up like the arc's.
  const bool ir_holds = NearestIrM() < config.ir_guard_m;
  if (ir_holds && cmd.speed_mps > 0.0f) {
    cmd.speed_mps = 0.0f;
    follower->Halt();
    cmd.reason = "IR guard";
    ++ir_holds_count;
  }
  last_limit = cmd.reason;
  last_steering_rad = out.steering_rad;
  // Held by the arc or the IR guard (not by the plan, not at the goal) for kArcHoldS: back up a
  // little, steering the other way, so the next try meets the plan at a better angle (a
  // three-point turn).
  constexpr double kArcHoldS = 1.5;
  const bool arc_holds = (arc_free_m < fo.stop_distance_m + 0.15 || ir_holds) && !plan.empty() &&
                         out.distance_to_goal_m > 1.0 && std::abs(e->speed_mps) < 0.05;
  if (!arc_holds) {
    arc_held_since_us = -1;
  } else if (arc_held_since_us < 0) {
    arc_held_since_us = ctx.now_us;
  } else if (ctx.now_us - arc_held_since_us >= core::FromSeconds(kArcHoldS)) {
    arc_held_since_us = -1;
    char why[64];
    std::snprintf(why, sizeof(why), "swept arc blocked %.2f m ahead", arc_free_m);
    StartBackup(ctx.now_us, -std::copysign(fo.max_steering_rad, out.steering_rad), why);
  }
  control->Publish(ctx.now_us, std::move(cmd));
  // Arrived: the follower stopped at the end of a plan that ends at the route's end (and not
  // short of it: a plan slid around an obstacle near the goal may end metres away), or the
  // estimate is stopped within the tolerance of the route's end.
  // Or the robot's projection on the route has reached its end and the car has stopped.
  constexpr double kPlanEndNearGoalM = 0.5;
  const double to_end = route.empty() ? 1e9 : (Vec2(e->x_m, e->y_m) - route.back()).norm();
  const double remaining_m = route_length_m - progress_s_m;
  const bool stopped = std::abs(e->speed_mps) < 0.05 && out.speed_mps < 0.05;
  // The plan is in odom, the route in map.
  const bool plan_ends_at_goal = plan_reaches_goal && !plan.empty() && !route.empty() &&
                                 (plan.back() - MapToOdom(*e, route.back())).norm() <
                                     std::max(config.arrival_tolerance_m, kPlanEndNearGoalM);
  if ((out.arrived && plan_ends_at_goal) || (to_end < config.arrival_tolerance_m && stopped) ||
      (plan_reaches_goal && remaining_m < config.arrival_tolerance_m && stopped)) {
    arrived_pending = true;
  }
}

// The nearest of the IR rangers' readings in the newest valid MEGA_STATE, m; infinity with none.
double NavigationGraph::Impl::NearestIrM() const {
  double nearest = std::numeric_limits<double>::infinity();
  if (const auto m = mega->Latest(); m && m->header.valid) {
    for (const float r : m->payload.ir_range_m) {
      if (r >= 0.0f) nearest = std::min(nearest, static_cast<double>(r));
    }
  }
  return nearest;
}

// The proximity the controller slows by: the nearest obstacle ahead of the car's front or a
// step beside its way, in the costmap or (a walker the costmap has not caught up with) in the
// newest scan; less what a closing walker covers in a second, its closing speed taken from the
// scan's clearance over successive scans.
double NavigationGraph::Impl::ProximityClearance(core::TimeUs now_us,
                                                 const planning::PathPose& odom, double speed_mps) {
  constexpr double kWalkerBandM = 0.6;
  constexpr double kLookS = 1.0;
  const double max_m = follower->options().slow_clearance_m + 2.0;
  constexpr core::TimeUs kScanMaxAgeUs = 500'000;
  if (const auto sc = scan->Latest(); sc && sc->header.valid && sc->header.seq != proximity_seq) {
    proximity_seq = sc->header.seq;
    const core::TimeUs scan_t_us = sc->header.sample_time_us;
    const auto& a = sc->payload.angle_rad;
    const auto& r = sc->payload.range_m;
    std::vector<Eigen::Vector2d>& pts = proximity_points;  // reused: no allocation at 50 Hz
    pts.clear();
    for (std::size_t i = 0; i < r.size() && i < a.size(); ++i) {
      if (r[i] > 0.05f && r[i] < max_m + 1.0f)
        pts.emplace_back(config.lidar_x_m + r[i] * std::cos(a[i]), r[i] * std::sin(a[i]));
    }
    const double c = planning::ForwardClearance(pts, kWalkerBandM, max_m);
    const double dt_s = core::ToSeconds(scan_t_us - scan_clearance_t_us);
    if (c < max_m && scan_clearance_m < max_m && dt_s > 0.0 && dt_s < 0.5) {
      const double closing = (scan_clearance_m - c) / dt_s - std::max(0.0, speed_mps);
      scan_closing_mps += 0.5 * (std::clamp(closing, 0.0, 2.0) - scan_closing_mps);
    } else if (c >= max_m) {
      scan_closing_mps = 0.0;
    }
    scan_clearance_m = c;
    scan_clearance_t_us = scan_t_us;
  }
  // A scan older than kScanMaxAgeUs (the lidar stopped) says nothing now.
  const bool scan_fresh = now_us - scan_clearance_t_us <= kScanMaxAgeUs;
  double nearest_m = scan_fresh ? scan_clearance_m : max_m;
  if (latest_costmap) {
    nearest_m =
        std::min(nearest_m, planning::ForwardClearance(*latest_costmap, odom, kWalkerBandM, max_m));
  }
  return std::max(0.0, nearest_m - (scan_fresh ? scan_closing_mps : 0.0) * kLookS);
}

// Once per costmap: the closing speed of what is on the arc ahead, from how its position along
// the odometer changes (0 for a parked car, the walking speed for a pedestrian coming towards
// the car), low-passed over a few costmaps; forgotten when the arc is free or what is on it
// jumps (the car steered onto another arc, the obstacle left it).
void NavigationGraph::Impl::TrackArcObstacle(core::TimeUs now_us, double arc_free_m) {
  // Another arc (the car steered): what is on it is another contact point; start again.
  constexpr double kSameArcRad = 0.05;
  const bool same_arc = std::abs(last_steering_rad - arc_steering_rad) < kSameArcRad;
  arc_steering_rad = last_steering_rad;
  if (!std::isfinite(arc_free_m) || !same_arc) {
    arc_obstacle_at_m = std::isfinite(arc_free_m) ? odometer_m + arc_free_m : -1.0;
    arc_obstacle_t_us = now_us;
    arc_closing_mps = 0.0;
    return;
  }
  const double at_m = odometer_m + arc_free_m;
  const double dt_s = core::ToSeconds(now_us - arc_obstacle_t_us);
  if (arc_obstacle_at_m >= 0.0 && dt_s > 0.0 && dt_s < 0.5) {
    const double closing = (arc_obstacle_at_m - at_m) / dt_s;
    if (std::abs(closing) < 3.0) {
      arc_closing_mps += 0.4 * (std::clamp(closing, 0.0, 2.0) - arc_closing_mps);
    } else {
      arc_closing_mps = 0.0;
    }
  }
  arc_obstacle_at_m = at_m;
  arc_obstacle_t_us = now_us;
}

bool NavigationGraph::Impl::Route(core::TimeUs now_us, std::string* why) {
  const auto e = Estimate(now_us);
  if (!e) {
    *why = "no converged estimate to route from";
    return false;
  }
  mapping::Router& router = *routing->router;
  auto from = router.SnapXy(e->x_m, e->y_m);
  if (!from.ok()) {
    *why = "start: " + from.status().message();
    return false;
  }
  auto to = router.Snap(goal_latlon->first, goal_latlon->second);
  if (!to.ok()) {
    *why = "goal: " + to.status().message();
    return false;
  }
  auto r = router.FindRoute(*from, *to);
  if (!r.ok()) {
    *why = r.status().message();
    return false;
  }
  std::vector<Vec2> xy = RouteXy(*r);
  // The robot's own position first, when it is off the route's start.
  if (!xy.empty() && (xy.front() - Vec2(e->x_m, e->y_m)).norm() > 0.05)
    xy.insert(xy.begin(), Vec2(e->x_m, e->y_m));
  if (xy.size() < 2) xy.push_back(xy.empty() ? Vec2(e->x_m, e->y_m) : xy.back());
  // Corners as arcs the car can follow without cutting them (a 1.2 m arc passes 0.5 m inside a
  // right-angle corner: on the pavement of a 2 m footway, where the kerbs are not).
  constexpr double kCornerRadiusM = 1.2;
  xy = planning::RoundCorners(xy, kCornerRadiusM);
  std::lock_guard<std::mutex> lock(mu);
  route = std::move(xy);
  route_length_m = Length(route);
  progress_s_m = 0.0;
  ++route_id;
  if (first_route.empty()) first_route = route;
  trace.routes.push_back(route);
  blocked_since_us = -1;
  blocked_pending = false;
  plan.clear();
  new_plan = true;
  plan_free_m = 0.0;
  return true;
}

void NavigationGraph::Impl::Act(const planning::MissionOutput& out, core::TimeUs now_us) {
  if (out.action != planning::MissionAction::kNone) {
    std::fprintf(stderr, "navigation: t=%.1f s mission %s -> %s%s%s\n", core::ToSeconds(now_us),
                 planning::MissionStateName(out.state), planning::MissionActionName(out.action),
                 out.reason.empty() ? "" : ": ", out.reason.c_str());
  }
  switch (out.action) {
    case planning::MissionAction::kRequestRoute:
    case planning::MissionAction::kRequestReroute: {
      if (out.action == planning::MissionAction::kRequestReroute) {
        std::vector<Vec2> r;
        {
          std::lock_guard<std::mutex> lock(mu);
          r = route;
          driving = false;
        }
        Vec2 p, dir;
        AtArc(r, std::max(0.0, out.blocked_at_s_m), &p, &dir);
        auto edge = routing->router->BlockEdgeNearXy(p.x(), p.y());
        std::fprintf(stderr, "navigation: route blocked at s=%.1f m (%.1f, %.1f): %s\n",
                     out.blocked_at_s_m, p.x(), p.y(),
                     edge.ok() ? ("edge " + std::to_string(*edge) + " blocked").c_str()
                               : edge.status().message().c_str());
        trace.blocked.push_back(p);
      }
      std::string why;
      planning::MissionEvent ev;
      ev.time_us = now_us;
      ev.goal_id = out.goal_id;
      if (Route(now_us, &why)) {
        ev.type = planning::MissionEvent::Type::kRouteReady;
      } else {
        ev.type = planning::MissionEvent::Type::kRouteFailed;
        ev.reason = "no route: " + why;
      }
      Act(mission->Handle(ev), now_us);
      break;
    }
    case planning::MissionAction::kStartDriving: {
      std::lock_guard<std::mutex> lock(mu);
      driving = true;
      break;
    }
    case planning::MissionAction::kStop: {
      std::lock_guard<std::mutex> lock(mu);
      driving = false;
      break;
    }
    case planning::MissionAction::kReportArrived:
      Finish(true, "", now_us);
      break;
    case planning::MissionAction::kReportFailed:
      Finish(false, out.reason, now_us);
      break;
    case planning::MissionAction::kNone:
      break;
  }
}

// Scoring (sim): distance, collisions and clearance from the truth; never used to drive.
void NavigationGraph::Impl::Score(core::TimeUs now_us) {
  (void)now_us;
  if (!truth) return;
  const auto t = truth->Latest();
  if (!t || t->header.seq == truth_seq) return;
  truth_seq = t->header.seq;
  const autopilot::sim_truth_t& s = t->payload;
  if (last_truth)
    summary.distance_m += std::hypot(s.x_m - last_truth->x_m, s.y_m - last_truth->y_m);
  if (s.collided && !last_collided) {
    ++summary.collisions;
    std::fprintf(stderr, "navigation: collision with %s at (%.2f, %.2f)\n",
                 s.collision_with.c_str(), s.x_m, s.y_m);
  }
  last_collided = s.collided;
  last_truth = s;
  if (clearance && goal_sent) {
    const double c =
        clearance->At(s.x_m, s.y_m, s.yaw_rad, core::ToSeconds(t->header.sample_time_us),
                      pedestrians_yield, yield_margin_m, pass_margin_m);
    if (summary.min_clearance_m < 0 || c < summary.min_clearance_m) summary.min_clearance_m = c;
  }
  if (trace.truth.empty() || (trace.truth.back() - Vec2(s.x_m, s.y_m)).norm() > 0.2)
    trace.truth.emplace_back(s.x_m, s.y_m);
}

void NavigationGraph::Impl::Finish(bool arrived, const std::string& reason, core::TimeUs now_us) {
  if (done) return;
  {
    std::lock_guard<std::mutex> lock(mu);
    done = true;
    driving = false;
  }
  summary.arrived = arrived;
  summary.time_s = core::ToSeconds(now_us);
  if (last_truth && !route.empty()) {
    summary.goal_error_m =
        std::hypot(last_truth->x_m - route.back().x(), last_truth->y_m - route.back().y());
  }
  char line[512];
  if (arrived) {
    std::snprintf(line, sizeof(line),
                  "mission=arrived distance_m=%.2f time_s=%.2f collisions=%d min_clearance_m=%.3f "
                  "goal_error_m=%.3f",
                  summary.distance_m, summary.time_s, summary.collisions, summary.min_clearance_m,
                  summary.goal_error_m);
  } else {
    std::string r = reason.empty() ? "unknown" : reason;
    std::replace(r.begin(), r.end(), '\n', ' ');
    std::snprintf(line, sizeof(line),
                  "mission=failed reason=\"%s\" distance_m=%.2f time_s=%.2f collisions=%d "
                  "min_clearance_m=%.3f",
                  r.c_str(), summary.distance_m, summary.time_s, summary.collisions,
                  summary.min_clearance_m);
  }
  summary.line = line;
  std::fprintf(stderr,
               "navigation: %d plans (%d slid, %d ompl, %d blocked, %d errors), %d re-routes, "
               "%d backups, %lld IR-guard holds, %lld plans touching; %lld depth frames, %lld "
               "camera obstacle points; %lld not-road boundaries, %lld points\n",
               plans, slid, ompl, blocked, plan_errors, mission->reroutes(), backups,
               static_cast<long long>(ir_holds_count), static_cast<long long>(touching_plans),
               static_cast<long long>(depth_frames), static_cast<long long>(depth_points),
               static_cast<long long>(road_boundaries),
               static_cast<long long>(road_boundary_points));
  if (launch.goals_from_lcm) {
    // The operator's missions: one line each, and the pilot waits for the next goal.
    std::printf("goal=\"%s\" %s\n", current_goal.c_str(), summary.line.c_str());
    std::fflush(stdout);
    return;
  }
  if (finished_callback) finished_callback();
}

// A new mission (an operator's goal): the per-mission state starts afresh; one still being
// driven ends as replaced.
void NavigationGraph::Impl::StartMission(const std::string& goal, core::TimeUs now_us) {
  if (!current_goal.empty() && !done) Finish(false, "replaced by the goal '" + goal + "'", now_us);
  std::fprintf(stderr, "navigation: t=%.1f s goal from the operator: %s\n", core::ToSeconds(now_us),
               goal.c_str());
  current_goal = goal;
  goal_latlon.reset();
  goal_error.clear();
  if (auto ll = ResolveGoal(*routing->places, goal); ll.ok()) {
    goal_latlon = *ll;
  } else {
    goal_error = ll.status().message();
  }
  goal_sent = false;
  start_us = now_us;
  refused_since_us = -1;
  summary = MissionSummary{};
  first_route.clear();
  std::lock_guard<std::mutex> lock(mu);  // the planner and controller tasks share the rest
  trace = MissionTrace{};
  awaiting_goal = false;
  done = false;
  mission_started = false;
  driving = false;
  route.clear();
  plan.clear();
  new_plan = true;
  arrived_pending = false;
  blocked_pending = false;
  blocked_since_us = -1;
  progress_s_m = 0.0;
  align_driven_m = 0.0;
  backup_from_m = -1.0;
  arc_held_since_us = -1;
  touching_since_us = -1;
  touching_first_us = -1;
}

void NavigationGraph::Impl::MissionStep(core::TaskContext& ctx) {
  std::optional<std::string> incoming;
  {
    std::lock_guard<std::mutex> lock(mu);
    incoming.swap(pending_goal);
  }
  if (incoming) StartMission(*incoming, ctx.now_us);
  if (done || current_goal.empty()) return;
  if (start_us < 0) start_us = ctx.now_us;
  Score(ctx.now_us);
  if (!goal_error.empty()) {
    Finish(false, goal_error, ctx.now_us);
    return;
  }
  if (ctx.now_us - start_us > core::FromSeconds(config.mission_timeout_s)) {
    Finish(false,
           std::string("timeout after ") +
               std::to_string(static_cast<int>(config.mission_timeout_s)) + " s in state " +
               planning::MissionStateName(mission->state()),
           ctx.now_us);
    return;
  }
  const auto e = Estimate(ctx.now_us);
  if (e && (trace.estimate.empty() || (trace.estimate.back() - Vec2(e->x_m, e->y_m)).norm() > 0.2))
    trace.estimate.emplace_back(e->x_m, e->y_m);
  const auto sv = safety->Latest();
  const bool allowed = sv && sv->payload.drive_allowed;
  if ((ctx.now_us - start_us) % core::FromSeconds(10.0) == 0) {
    std::lock_guard<std::mutex> lock(mu);
    std::fprintf(stderr,
                 "navigation: t=%.0f s estimate %s (%.2f, %.2f) truth (%.2f, %.2f) driving=%d "
                 "limit=%s free=%.2f plan=%zu safety=%s\n",
                 core::ToSeconds(ctx.now_us), e ? "ok" : "none", e ? e->x_m : 0.0, e ? e->y_m : 0.0,
                 last_truth ? last_truth->x_m : 0.0, last_truth ? last_truth->y_m : 0.0,
                 driving ? 1 : 0, last_limit.c_str(), plan_free_m, plan.size(),
                 sv ? sv->payload.reason.c_str() : "none");
    if (!e) {
      const auto raw = pose->Latest();
      std::fprintf(stderr, "navigation: estimate not usable: %s\n",
                   raw ? raw->payload.status.c_str() : "no POSE_ESTIMATE");
    }
  }
  if (!goal_sent) {
    // The goal goes in once the estimate has converged and the supervisor allows driving.
    if (!e || !allowed) return;
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kGoal;
    ev.time_us = ctx.now_us;
    ev.goal = current_goal;
    goal_sent = true;
    {
      std::lock_guard<std::mutex> lock(mu);
      mission_started = true;
    }
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  // The supervisor refusing for long fails the mission (the gate already holds the car).
  if (!allowed) {
    if (refused_since_us < 0) refused_since_us = ctx.now_us;
    if (ctx.now_us - refused_since_us > core::FromSeconds(config.failsafe_timeout_s)) {
      Finish(false, "failsafe: " + (sv ? sv->payload.reason : std::string("no safety verdict")),
             ctx.now_us);
      return;
    }
  } else {
    refused_since_us = -1;
  }
  bool arrived = false, blocked_now = false;
  double blocked_s = -1.0;
  {
    std::lock_guard<std::mutex> lock(mu);
    arrived = arrived_pending;
    arrived_pending = false;
    if (blocked_pending && driving) {
      blocked_now = true;
      blocked_s = blocked_at_s_m;
      blocked_pending = false;
    }
  }
  if (arrived && mission->state() == planning::MissionState::kDriving) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kArrived;
    ev.time_us = ctx.now_us;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  if (blocked_now) {
    planning::MissionEvent ev;
    ev.type = planning::MissionEvent::Type::kBlocked;
    ev.time_us = ctx.now_us;
    ev.blocked_at_s_m = blocked_s;
    Act(mission->Handle(ev), ctx.now_us);
    return;
  }
  Act(mission->Tick(ctx.now_us), ctx.now_us);
}

NavigationGraph::NavigationGraph(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
NavigationGraph::~NavigationGraph() = default;

core::StatusOr<std::unique_ptr<NavigationGraph>> NavigationGraph::Create(
    const AppConfig& config, const NavigationLaunch& launch, core::ChannelRegistry* registry,
    const core::LatestChannel<autopilot::pose_estimate_t>* pose,
    core::LatestChannel<autopilot::drive_command_t>* control, std::function<void()> finished) {
  auto g = std::make_unique<Impl>();
  g->config = config.navigation;
  g->launch = launch;
  g->finished_callback = std::move(finished);
  g->vehicle = config.sim.vehicle;
  g->pedestrians_yield = config.sim.pedestrians_yield;
  g->yield_margin_m = config.sim.pedestrian_yield_margin_m;
  g->pass_margin_m = config.sim.pedestrian_pass_margin_m;
  const auto bad = [&](const std::string& what, const core::Status& s) {
    return core::InvalidArgumentError(config.path + ": [navigation] " + what + ": " + s.message());
  };
  auto routing = LoadRouting(config.site_path);
  if (!routing.ok()) return bad("map", routing.status());
  g->routing = std::move(routing).value();
  g->current_goal = launch.goal;
  g->awaiting_goal = launch.goal.empty();
  if (!launch.goal.empty()) {
    auto goal = ResolveGoal(*g->routing->places, launch.goal);
    if (goal.ok()) {
      g->goal_latlon = *goal;
    } else {
      g->goal_error = goal.status().message();
    }
  }

  mapping::LocalCostmap::Options co;
  co.window_size_m = g->config.costmap_window_m;
  co.resolution_m = g->config.costmap_resolution_m;
  co.recenter_distance_m = std::min(1.0, co.window_size_m / 4);
  co.max_range_m = std::min(10.0, 0.5 * co.window_size_m * std::sqrt(2.0));
  co.no_return_clear_range_m = std::min(4.0, co.max_range_m);
  co.obstacle_max_age_s = config.camera.obstacle_memory_s;
  auto cm = mapping::LocalCostmap::Create(co);
  if (!cm.ok()) return bad("costmap", cm.status());
  g->costmap.emplace(std::move(cm).value());

  planning::LocalPlanner::Options po;
  po.look_ahead_m = g->config.look_ahead_m;
  // Deterministic on the virtual clock: the iteration bound ends the OMPL search, the time
  // budget is a far backstop.
  po.ompl_max_iterations = 600;
  po.ompl_time_budget_s = 5.0;
  po.seed = static_cast<std::uint32_t>(launch.seed);
  // The costmap sits in the map frame of a GNSS-fused estimate that moves by decimetres between
  // fixes: more cushion than the planner's default.
  po.safety_cushion_m = 0.15;
  auto planner = planning::LocalPlanner::Create(po);
  if (!planner.ok()) return bad("local planner", planner.status());
  g->planner.emplace(std::move(planner).value());

  control::PathFollower::Options fo;
  fo.wheelbase_m = config.sim.vehicle.wheelbase_m;
  fo.max_speed_mps = g->config.max_speed_mps;
  auto follower = control::PathFollower::Create(fo);
  if (!follower.ok()) return bad("path follower", follower.status());
  g->follower.emplace(std::move(follower).value());

  planning::Mission::Options mo;
  mo.max_reroutes = g->config.max_reroutes;
  auto mission = planning::Mission::Create(mo);
  if (!mission.ok()) return bad("mission", mission.status());
  g->mission.emplace(std::move(mission).value());

  g->pose = pose;
  g->control = control;
  g->scan = registry->FindLatest<autopilot::scan_t>(kScan);
  g->mega = registry->FindLatest<autopilot::mega_state_t>(kMegaState);
  g->safety = registry->FindLatest<autopilot::safety_status_t>(kSafetyStatus);
  if (!g->pose || !g->scan || !g->mega || !g->safety || !g->control)
    return core::InternalError(
        "navigation needs POSE_ESTIMATE, SCAN, MEGA_STATE, SAFETY_STATUS, CONTROL_COMMAND");
  if (launch.simulate) {
    g->truth = registry->FindLatest<autopilot::sim_truth_t>(kSimTruth);
    auto site = sim::LoadSite(config.site_path);
    if (!site.ok()) return site.status();
    sim::World::Options wo = sim::WorldOptionsFromSite(*site, launch.seed);
    wo.placed_boxes = launch.placed_boxes;
    wo.pedestrian_patience_s = config.sim.pedestrian_patience_s;
    auto world = sim::World::FromOsmFile(site->map_path, wo);
    if (!world.ok()) return world.status();
    g->clearance.emplace(std::move(world).value(), config.sim.vehicle);
  }
  g->costmap_out = Logged<autopilot::costmap_t>(registry, kCostmap);
  if (config.camera.depth) {
    g->depth = registry->FindLatest<DepthFrame>(kDepthImage);
    const perception::PinholeCamera cam = DepthCameraOf(config.camera);
    perception::DepthObstacles::Options dopt;
    dopt.stride = 1;
    auto d = perception::DepthObstacles::Create(cam, dopt);
    if (!d.ok()) return bad("depth camera", d.status());
    g->depth_obstacles.emplace(std::move(d).value());
  }
  // Absent without camera frames (a replay): the costmap then has no camera layer.
  if (config.camera.road_obstacles)
    g->road_boundary = registry->FindLatest<RoadBoundary>(kRoadBoundary);
  return std::unique_ptr<NavigationGraph>(new NavigationGraph(std::move(g)));
}

core::TaskStep NavigationGraph::StepFor(const std::string& task) {
  Impl* g = impl_.get();
  if (task == kCostmapTask)
    return [g](core::TaskContext& ctx) { g->costmap_times.Time([&] { g->CostmapStep(ctx); }); };
  if (task == kLocalPlannerTask)
    return [g](core::TaskContext& ctx) { g->planner_times.Time([&] { g->PlannerStep(ctx); }); };
  if (task == kPathControllerTask) {
    return
        [g](core::TaskContext& ctx) { g->controller_times.Time([&] { g->ControllerStep(ctx); }); };
  }
  if (task == kMissionTask)
    return [g](core::TaskContext& ctx) { g->mission_times.Time([&] { g->MissionStep(ctx); }); };
  return {};
}

void NavigationGraph::RequestGoal(const std::string& goal) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->pending_goal = goal;
}

MissionSummary NavigationGraph::Finish(core::TimeUs now_us) {
  Impl& g = *impl_;
  if (!g.done && !g.current_goal.empty())
    g.Finish(false, "stopped before the mission ended", now_us);
  // RUNTIME_STATS has virtual (zero) execution times in sim; these are the wall-clock ones.
  for (auto& [name, t] : {std::pair<const char*, StepTimes*>{kCostmapTask, &g.costmap_times},
                          {kLocalPlannerTask, &g.planner_times},
                          {kPathControllerTask, &g.controller_times},
                          {kMissionTask, &g.mission_times}}) {
    std::fprintf(stderr, "navigation: task %s\n", t->Summary(name).c_str());
  }
  if (!g.launch.report_png.empty()) {
    g.trace.goal = g.route.empty() ? std::nullopt : std::optional<Vec2>(g.route.back());
    const core::Status s =
        WriteMissionReport(g.launch.report_png, *g.routing->graph,
                           g.clearance ? &g.clearance->world() : nullptr, g.trace, g.summary.line);
    if (!s.ok()) std::fprintf(stderr, "navigation: report: %s\n", s.message().c_str());
  }
  return g.summary;
}

core::StatusOr<std::vector<CampaignMission>> PlanCampaign(const AppConfig& config, int count,
                                                          std::uint64_t seed) {
  auto routing = LoadRouting(config.site_path);
  if (!routing.ok()) return routing.status();
  auto site = sim::LoadSite(config.site_path);
  if (!site.ok()) return site.status();
  auto world = sim::World::FromOsmFile(site->map_path, sim::WorldOptionsFromSite(*site, seed));
  if (!world.ok()) return world.status();
  const NavigationConfig& nav = config.navigation;
  // Candidate places: named, found by the simulator (start) and the place index (goal).
  std::vector<std::string> names;
  for (const sim::Place& p : world->places()) {
    if (p.name.empty() || !(*routing)->places->Resolve(p.name).ok()) continue;
    if (std::find(names.begin(), names.end(), p.name) == names.end()) names.push_back(p.name);
  }
  if (names.size() < 2) return core::NotFoundError("the site has fewer than two named places");
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + 6);
  std::vector<CampaignMission> out;
  mapping::Router& router = *(*routing)->router;
  for (int attempt = 0; static_cast<int>(out.size()) < count && attempt < 2000 * count; ++attempt) {
    const std::string& a = names[rng() % names.size()];
    const std::string& b = names[rng() % names.size()];
    if (a == b) continue;
    // Each pair once while fresh pairs are still being found.
    if (attempt < 1000 * count &&
        std::any_of(out.begin(), out.end(), [&](const CampaignMission& o) {
          return o.start_place == a && o.goal_place == b;
        })) {
      continue;
    }
    const auto start = world->FindPlace(a);
    auto goal = ResolveGoal(*(*routing)->places, b);
    if (!start || !goal.ok()) continue;
    const sim::Point2 sp = start->entrance.value_or(start->position);
    auto from = router.SnapXy(sp.x_m, sp.y_m);
    auto to = router.Snap(goal->first, goal->second);
    if (!from.ok() || !to.ok()) continue;
    auto route = router.FindRoute(*from, *to);
    if (!route.ok()) continue;
    if (route->length_m < nav.campaign_min_route_m || route->length_m > nav.campaign_max_route_m)
      continue;
    CampaignMission m;
    m.start_place = a;
    m.goal_place = b;
    m.route_length_m = route->length_m;
    const std::vector<Vec2> xy = RouteXy(*route);
    const double len = Length(xy);
    // Boxes beside the centre line, at least 6 m from either end and from each other.
    std::vector<double> at;
    for (int k = 0; k < nav.campaign_obstacles; ++k) {
      for (int tries = 0; tries < 20; ++tries) {
        if (len < 14.0) break;
        const double s = Uniform(&rng, 6.0, len - 6.0);
        if (std::any_of(at.begin(), at.end(), [&](double o) { return std::abs(o - s) < 6.0; }))
          continue;
        at.push_back(s);
        Vec2 p, dir;
        AtArc(xy, s, &p, &dir);
        const Vec2 n(-dir.y(), dir.x());
        const double side = (rng() & 1) != 0 ? 1.0 : -1.0;
        const Vec2 c = p + n * (side * Uniform(&rng, 0.4, 0.55));
        sim::PlacedBox box;
        box.x_m = c.x();
        box.y_m = c.y();
        box.yaw_rad = std::atan2(dir.y(), dir.x());
        box.length_m = 0.4;
        box.width_m = 0.4;
        box.height_m = nav.campaign_obstacle_height_m;
        m.boxes.push_back(box);
        break;
      }
    }
    if (nav.campaign_gnss_outage_s > 0) {
      m.gnss_outage_from_s = Uniform(&rng, 12.0, 25.0);
      m.gnss_outage_for_s = nav.campaign_gnss_outage_s;
    }
    out.push_back(std::move(m));
  }
  if (static_cast<int>(out.size()) < count) {
    return core::NotFoundError("only " + std::to_string(out.size()) +
                               " place pairs have a route of " +
                               std::to_string(nav.campaign_min_route_m) + ".." +
                               std::to_string(nav.campaign_max_route_m) + " m");
  }
  return out;
}

}  // namespace autopilot::app
