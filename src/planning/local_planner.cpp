#include "autopilot/planning/local_planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

#include "local_planner_internal.hpp"

namespace autopilot::planning {

using local_planner_detail::Costmap2d;
using local_planner_detail::InitOmplOnce;
using local_planner_detail::kFar;
using local_planner_detail::Margin;
using local_planner_detail::ObstacleField;
using local_planner_detail::PlanOmpl;

namespace {

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Headings along a polyline of poses: central differences, one-sided at the ends.
void SetHeadings(std::vector<PathPose>* poses) {
  const std::size_t n = poses->size();
  if (n < 2) return;
  for (std::size_t i = 0; i < n; ++i) {
    const PathPose& a = (*poses)[i == 0 ? 0 : i - 1];
    const PathPose& b = (*poses)[i + 1 == n ? n - 1 : i + 1];
    (*poses)[i].yaw_rad = std::atan2(b.y_m - a.y_m, b.x_m - a.x_m);
  }
}

struct SlideResult {
  bool free = false;
  std::vector<PathPose> poses;
  double max_displacement_m = 0.0;
  int iterations = 0;
  std::string reason;
};

}  // namespace

const char* LocalPlanStatusName(LocalPlanStatus status) {
  switch (status) {
    case LocalPlanStatus::kFollowRoute:
      return "follow_route";
    case LocalPlanStatus::kSlid:
      return "slid";
    case LocalPlanStatus::kOmpl:
      return "ompl";
    case LocalPlanStatus::kBlocked:
      return "blocked";
  }
  return "unknown";
}

core::Status LocalPlanner::Options::Validate() const {
  auto bad = [](const std::string& what) {
    return core::InvalidArgumentError("planning::LocalPlanner::Options: " + what);
  };
  if (!(InRange(look_ahead_m, 0.5, 50.0) && look_ahead_m > 0.5)) {
    return bad("look_ahead_m must be in (0.5, 50]");
  }
  if (!(InRange(waypoint_spacing_m, 0.01, 2.0) && waypoint_spacing_m > 0.01)) {
    return bad("waypoint_spacing_m must be in (0.01, 2]");
  }
  if (footprint.empty()) return bad("footprint needs at least one circle");
  for (const FootprintCircle& c : footprint) {
    if (!InRange(c.offset_x_m, -5.0, 5.0) || !(InRange(c.radius_m, 0.0, 5.0) && c.radius_m > 0)) {
      return bad("footprint circles need offset_x_m in [-5, 5] and radius_m in (0, 5]");
    }
  }
  if (!InRange(safety_cushion_m, 0.0, 2.0)) return bad("safety_cushion_m must be in [0, 2]");
  if (!(InRange(slide_step_m, 0.0, 1.0) && slide_step_m > 0)) {
    return bad("slide_step_m must be in (0, 1]");
  }
  if (!(InRange(chain_sigma_m, 0.0, 10.0) && chain_sigma_m > 0)) {
    return bad("chain_sigma_m must be in (0, 10]");
  }
  if (!(InRange(max_displacement_m, 0.0, 10.0) && max_displacement_m > 0)) {
    return bad("max_displacement_m must be in (0, 10]");
  }
  if (max_slide_iterations < 1 || max_slide_iterations > 1'000'000) {
    return bad("max_slide_iterations must be in [1, 1e6]");
  }
  if (obstacle_cost < 1 || obstacle_cost > 254) return bad("obstacle_cost must be in [1, 254]");
  if (!(InRange(turning_radius_m, 0.0, 20.0) && turning_radius_m > 0)) {
    return bad("turning_radius_m must be in (0, 20]");
  }
  if (!(InRange(ompl_time_budget_s, 0.0, 10.0) && ompl_time_budget_s > 0)) {
    return bad("ompl_time_budget_s must be in (0, 10]");
  }
  if (!(InRange(ompl_max_step_m, 0.0, 20.0) && ompl_max_step_m > 0)) {
    return bad("ompl_max_step_m must be in (0, 20]");
  }
  if (!InRange(ompl_bounds_margin_m, 0.5, 50.0)) {
    return bad("ompl_bounds_margin_m must be in [0.5, 50]");
  }
  if (!(InRange(ompl_check_step_m, 0.0, 1.0) && ompl_check_step_m > 0)) {
    return bad("ompl_check_step_m must be in (0, 1]");
  }
  if (!InRange(ompl_goal_bias, 0.0, 1.0)) return bad("ompl_goal_bias must be in [0, 1]");
  if (!(InRange(ompl_goal_tolerance_m, 0.0, 2.0) && ompl_goal_tolerance_m > 0)) {
    return bad("ompl_goal_tolerance_m must be in (0, 2]");
  }
  return core::Status::Ok();
}

core::StatusOr<LocalPlanner> LocalPlanner::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  InitOmplOnce(options.seed);
  return LocalPlanner(options);
}

std::vector<PathPose> LocalPlanner::CropRoute(const std::vector<Eigen::Vector2d>& route,
                                              const PathPose& robot, double* start_s_m) const {
  std::vector<PathPose> out;
  *start_s_m = 0.0;
  if (route.empty()) return out;
  if (route.size() == 1) {
    out.push_back({route[0].x(), route[0].y(), robot.yaw_rad});
    return out;
  }
  // Projection of the robot on the nearest segment.
  const Eigen::Vector2d p(robot.x_m, robot.y_m);
  std::size_t best_seg = 0;
  double best_t = 0.0;
  double best_d2 = std::numeric_limits<double>::infinity();
  double s_before = 0.0;
  double best_s = 0.0;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) {
    const Eigen::Vector2d ab = route[i + 1] - route[i];
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - route[i]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (route[i] + t * ab - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_seg = i;
      best_t = t;
      best_s = s_before + t * std::sqrt(len2);
    }
    s_before += std::sqrt(len2);
  }
  *start_s_m = best_s;
  // Walk look_ahead_m along the route, a waypoint every waypoint_spacing_m.
  const double spacing = options_.waypoint_spacing_m;
  std::size_t seg = best_seg;
  Eigen::Vector2d at = route[seg] + best_t * (route[seg + 1] - route[seg]);
  double travelled = 0.0;
  double to_next_sample = 0.0;
  const auto heading_of = [&](std::size_t i) {
    const Eigen::Vector2d d = route[i + 1] - route[i];
    return std::atan2(d.y(), d.x());
  };
  while (true) {
    const Eigen::Vector2d end = route[seg + 1];
    const double left = (end - at).norm();
    if (to_next_sample <= left) {
      at += (end - at) * (left > 0.0 ? to_next_sample / left : 0.0);
      travelled += to_next_sample;
      out.push_back({at.x(), at.y(), heading_of(seg)});
      if (travelled >= options_.look_ahead_m - 1e-9) break;
      to_next_sample = std::min(spacing, options_.look_ahead_m - travelled);
      continue;
    }
    to_next_sample -= left;
    travelled += left;
    at = end;
    if (seg + 2 >= route.size()) {
      // Route ends inside the look-ahead: its last point is the last waypoint.
      const PathPose last{at.x(), at.y(), heading_of(seg)};
      if (out.empty() || std::hypot(out.back().x_m - last.x_m, out.back().y_m - last.y_m) > 1e-9) {
        out.push_back(last);
      }
      break;
    }
    ++seg;
  }
  return out;
}

namespace {

SlideResult Slide(const std::vector<PathPose>& base, const ObstacleField& field,
                  const LocalPlanner::Options& o) {
  SlideResult result;
  const std::size_t n = base.size();
  std::vector<double> s(n, 0.0);
  for (std::size_t i = 1; i < n; ++i) {
    s[i] = s[i - 1] + std::hypot(base[i].x_m - base[i - 1].x_m, base[i].y_m - base[i - 1].y_m);
  }
  std::vector<Eigen::Vector2d> normal(n);
  for (std::size_t i = 0; i < n; ++i) {
    normal[i] = {-std::sin(base[i].yaw_rad), std::cos(base[i].yaw_rad)};  // left of the route
  }
  std::vector<double> displacement(n, 0.0);
  std::vector<int> side(n, 0);
  result.poses = base;
  const double reach_m = 3.0 * o.chain_sigma_m;
  for (int iteration = 0; iteration <= o.max_slide_iterations; ++iteration) {
    for (std::size_t i = 0; i < n; ++i) {
      result.poses[i].x_m = base[i].x_m + displacement[i] * normal[i].x();
      result.poses[i].y_m = base[i].y_m + displacement[i] * normal[i].y();
    }
    if (n >= 2) SetHeadings(&result.poses);
    std::size_t worst = n;
    double worst_margin = 0.0;
    Eigen::Vector2d worst_centre;
    for (std::size_t i = 0; i < n; ++i) {
      Eigen::Vector2d centre;
      const PathPose& p = result.poses[i];
      const double m =
          Margin(field, o.footprint, o.safety_cushion_m, p.x_m, p.y_m, p.yaw_rad, &centre);
      if (m < worst_margin) {
        worst_margin = m;
        worst = i;
        worst_centre = centre;
      }
    }
    result.iterations = iteration;
    if (worst == n) {
      result.free = true;
      return result;
    }
    if (iteration == o.max_slide_iterations) break;
    // Which way: a side already chosen nearby on the chain, else away from the obstacle.
    if (side[worst] == 0) {
      double nearest = reach_m;
      for (std::size_t j = 0; j < n; ++j) {
        if (side[j] != 0 && std::abs(s[j] - s[worst]) < nearest) {
          nearest = std::abs(s[j] - s[worst]);
          side[worst] = side[j];
        }
      }
    }
    if (side[worst] == 0) {
      const double along = field.Gradient(worst_centre.x(), worst_centre.y()).dot(normal[worst]);
      if (std::abs(along) > 1e-9) {
        side[worst] = along > 0.0 ? 1 : -1;
      } else {
        // Head-on: go to the side with more room half a metre out.
        const PathPose& p = result.poses[worst];
        const double left =
            field.Distance(p.x_m + 0.5 * normal[worst].x(), p.y_m + 0.5 * normal[worst].y());
        const double right =
            field.Distance(p.x_m - 0.5 * normal[worst].x(), p.y_m - 0.5 * normal[worst].y());
        side[worst] = left >= right ? 1 : -1;
      }
    }
    for (std::size_t j = 0; j < n; ++j) {
      const double ds = s[j] - s[worst];
      if (std::abs(ds) > reach_m) continue;
      const double w = std::exp(-0.5 * (ds * ds) / (o.chain_sigma_m * o.chain_sigma_m));
      displacement[j] += side[worst] * o.slide_step_m * w;
      result.max_displacement_m = std::max(result.max_displacement_m, std::abs(displacement[j]));
    }
    if (result.max_displacement_m > o.max_displacement_m) {
      char buffer[96];
      std::snprintf(buffer, sizeof(buffer), "sliding needs more than %.2f m at route s=%.2f m",
                    o.max_displacement_m, s[worst]);
      result.reason = buffer;
      return result;
    }
  }
  result.reason = "sliding did not converge within max_slide_iterations";
  return result;
}

}  // namespace

namespace {

// Arc length along `path` (the plan's waypoints, or the route when blocked) that the footprint,
// without cushion, can travel before it touches an obstacle; +inf if it never does.
double FreeDistance(const std::vector<PathPose>& path, const ObstacleField& field,
                    const std::vector<FootprintCircle>& footprint) {
  // The last free waypoint's arc length: short of the true contact by less than one spacing.
  double s = 0.0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const double step =
        i > 0 ? std::hypot(path[i].x_m - path[i - 1].x_m, path[i].y_m - path[i - 1].y_m) : 0.0;
    if (Margin(field, footprint, 0.0, path[i].x_m, path[i].y_m, path[i].yaw_rad) < 0.0) return s;
    s += step;
  }
  return std::numeric_limits<double>::infinity();
}

LocalPlan Finish(LocalPlan plan, const std::vector<PathPose>& route_poses,
                 const ObstacleField& field, const LocalPlanner::Options& o) {
  plan.free_distance_m = FreeDistance(
      plan.status == LocalPlanStatus::kBlocked ? route_poses : plan.waypoints, field, o.footprint);
  return plan;
}

}  // namespace

core::StatusOr<LocalPlan> LocalPlanner::Plan(const std::vector<Eigen::Vector2d>& route,
                                             const PathPose& robot,
                                             const mapping::Costmap2d& costmap) const {
  if (route.empty()) return core::InvalidArgumentError("local planner: empty route");
  for (const Eigen::Vector2d& p : route) {
    if (!p.allFinite()) return core::InvalidArgumentError("local planner: route not finite");
  }
  if (!std::isfinite(robot.x_m) || !std::isfinite(robot.y_m) || !std::isfinite(robot.yaw_rad)) {
    return core::InvalidArgumentError("local planner: robot pose not finite");
  }
  if (costmap.width <= 0 || costmap.height <= 0 || !(costmap.resolution_m > 0.0) ||
      costmap.cells.size() !=
          static_cast<std::size_t>(costmap.width) * static_cast<std::size_t>(costmap.height)) {
    return core::InvalidArgumentError("local planner: costmap has no cells");
  }
  const Options& o = options_;
  LocalPlan plan;
  const std::vector<PathPose> base = CropRoute(route, robot, &plan.route_start_s_m);
  const ObstacleField field(costmap, o.obstacle_cost, o.unknown_is_obstacle);

  // First collision on the route as given.
  for (std::size_t i = 0; i < base.size(); ++i) {
    if (Margin(field, o.footprint, o.safety_cushion_m, base[i].x_m, base[i].y_m, base[i].yaw_rad) <
        0.0) {
      plan.blocked_at_s_m = plan.route_start_s_m + static_cast<double>(i) * o.waypoint_spacing_m;
      break;
    }
  }
  if (plan.blocked_at_s_m < 0.0) {
    plan.status = LocalPlanStatus::kFollowRoute;
    plan.waypoints = base;
    return Finish(std::move(plan), base, field, o);
  }
  if (Margin(field, o.footprint, 0.0, robot.x_m, robot.y_m, robot.yaw_rad) < 0.0) {
    plan.reason = "the robot's footprint touches an obstacle";
    plan.touching = true;
    return Finish(std::move(plan), base, field, o);
  }
  const SlideResult slid = Slide(base, field, o);
  plan.slide_iterations = slid.iterations;
  if (slid.free) {
    plan.status = LocalPlanStatus::kSlid;
    plan.waypoints = slid.poses;
    plan.max_displacement_m = slid.max_displacement_m;
    return Finish(std::move(plan), base, field, o);
  }
  if (!o.ompl_fallback) {
    plan.reason = slid.reason;
    return Finish(std::move(plan), base, field, o);
  }
  // Goal: the farthest free route waypoint beyond the first collision.
  const auto first_collision = static_cast<std::size_t>(
      std::lround((plan.blocked_at_s_m - plan.route_start_s_m) / o.waypoint_spacing_m));
  std::size_t goal = base.size();
  for (std::size_t i = base.size(); i-- > first_collision + 1;) {
    if (Margin(field, o.footprint, o.safety_cushion_m, base[i].x_m, base[i].y_m, base[i].yaw_rad) >=
            0.0 &&
        field.Inside(base[i].x_m, base[i].y_m)) {
      goal = i;
      break;
    }
  }
  if (goal == base.size()) {
    plan.reason =
        slid.reason + "; no free route waypoint beyond the obstacle within the look-ahead";
    return Finish(std::move(plan), base, field, o);
  }
  auto path = PlanOmpl(robot, base[goal], costmap, field, o);
  if (!path.ok()) {
    plan.reason = slid.reason + "; " + path.status().message();
    return Finish(std::move(plan), base, field, o);
  }
  plan.status = LocalPlanStatus::kOmpl;
  plan.waypoints = std::move(path).value();  // ends at the goal: the route beyond it collides
  return Finish(std::move(plan), base, field, o);
}

std::vector<FootprintCircle> TwoCircleFootprint(double length_m, double width_m,
                                                double rear_overhang_m) {
  const double quarter = 0.25 * length_m;
  const double radius = std::hypot(quarter, 0.5 * width_m);
  return {{quarter - rear_overhang_m, radius}, {3.0 * quarter - rear_overhang_m, radius}};
}

}  // namespace autopilot::planning
