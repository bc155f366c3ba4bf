#include "autopilot/planning/local_planner.hpp"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/spaces/DubinsStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>

namespace autopilot::planning {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using mapping::Costmap2d;

constexpr double kFar = 1e9;  // distance where there is no obstacle

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

void InitOmplOnce(std::uint32_t seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);  // results carry the reasons
    ompl::RNG::setSeed(seed);
  });
}

// Exact Euclidean distance (m) from each cell centre to the nearest obstacle cell centre.
class ObstacleField {
 public:
  ObstacleField(const Costmap2d& grid, std::uint8_t obstacle_cost, bool unknown_is_obstacle)
      : grid_(grid) {
    cv::Mat free(grid.height, grid.width, CV_8U);
    for (int row = 0; row < grid.height; ++row) {
      auto* out = free.ptr<std::uint8_t>(row);
      for (int col = 0; col < grid.width; ++col) {
        const std::uint8_t c = grid.AtCell(col, row);
        const bool obstacle = c == Costmap2d::kUnknown ? unknown_is_obstacle : c >= obstacle_cost;
        any_ = any_ || obstacle;
        out[col] = obstacle ? 0 : 255;
      }
    }
    if (any_) {
      cv::distanceTransform(free, distance_cells_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    }
  }

  bool Inside(double x_m, double y_m) const {
    int col = 0;
    int row = 0;
    return grid_.CellOf(x_m, y_m, &col, &row);
  }

  // Distance from the cell holding (x, y) to the nearest obstacle; kFar outside or with none.
  double Distance(double x_m, double y_m) const {
    int col = 0;
    int row = 0;
    if (!any_ || !grid_.CellOf(x_m, y_m, &col, &row)) return kFar;
    return static_cast<double>(distance_cells_.at<float>(row, col)) * grid_.resolution_m;
  }

  // Direction of steepest increase of the distance (away from the nearest obstacle).
  Eigen::Vector2d Gradient(double x_m, double y_m) const {
    const double h = grid_.resolution_m;
    return {Distance(x_m + h, y_m) - Distance(x_m - h, y_m),
            Distance(x_m, y_m + h) - Distance(x_m, y_m - h)};
  }

 private:
  const Costmap2d& grid_;
  bool any_ = false;
  cv::Mat distance_cells_;
};

// Smallest clearance of the footprint at a pose: min over circles of distance - (r + cushion);
// negative when it collides. *worst gets the centre of the worst circle.
double Margin(const ObstacleField& field, const std::vector<FootprintCircle>& footprint,
              double cushion_m, double x_m, double y_m, double yaw_rad,
              Eigen::Vector2d* worst = nullptr) {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  double margin = kFar;
  for (const FootprintCircle& circle : footprint) {
    const double cx = x_m + circle.offset_x_m * c;
    const double cy = y_m + circle.offset_x_m * s;
    const double m = field.Distance(cx, cy) - (circle.radius_m + cushion_m);
    if (m < margin) {
      margin = m;
      if (worst != nullptr) *worst = {cx, cy};
    }
  }
  return margin;
}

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

// Uniform SE2 sampler with its own seed, so a plan's samples do not depend on earlier plans.
class SeededSe2Sampler : public ob::StateSampler {
 public:
  SeededSe2Sampler(const ob::StateSpace* space, std::uint32_t seed) : ob::StateSampler(space) {
    rng_.setLocalSeed(seed);
    const auto* se2 = space->as<ob::SE2StateSpace>();
    bounds_ = se2->getBounds();
  }
  void sampleUniform(ob::State* state) override {
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setX(rng_.uniformReal(bounds_.low[0], bounds_.high[0]));
    s->setY(rng_.uniformReal(bounds_.low[1], bounds_.high[1]));
    s->setYaw(rng_.uniformReal(-std::numbers::pi, std::numbers::pi));
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    const auto* n = near->as<ob::SE2StateSpace::StateType>();
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setX(std::clamp(n->getX() + rng_.uniformReal(-distance, distance), bounds_.low[0],
                       bounds_.high[0]));
    s->setY(std::clamp(n->getY() + rng_.uniformReal(-distance, distance), bounds_.low[1],
                       bounds_.high[1]));
    s->setYaw(std::remainder(n->getYaw() + rng_.uniformReal(-distance, distance),
                             2.0 * std::numbers::pi));
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stddev) override {
    const auto* m = mean->as<ob::SE2StateSpace::StateType>();
    auto* s = state->as<ob::SE2StateSpace::StateType>();
    s->setX(std::clamp(rng_.gaussian(m->getX(), stddev), bounds_.low[0], bounds_.high[0]));
    s->setY(std::clamp(rng_.gaussian(m->getY(), stddev), bounds_.low[1], bounds_.high[1]));
    s->setYaw(std::remainder(rng_.gaussian(m->getYaw(), stddev), 2.0 * std::numbers::pi));
  }

 private:
  ob::RealVectorBounds bounds_{2};
};

// OMPL 1.5's Dubins formulas check their own results with assert() (on in Debian's build) and
// abort the process when an angle of a path word lands within 5e-7 of 0 or 2 pi: the snap to 0
// (its mod2pi) times a long straight part p exceeds the 2e-6 check (seen here: t = 2 pi - 4.7e-7,
// p = 13.8). The same happens at the words' existence boundaries. NearDubinsBoundary evaluates
// the six words' discriminants and angles from the Dubins equations (Shkel & Lumelsky 2001,
// with OMPL's conventions) and flags a pair near any of these boundaries; the caller then turns
// the second pose a little (1e-4 rad steps) before OMPL sees it.
bool NearDubinsBoundary(const ob::State* from, const ob::State* to, double rho) {
  const auto* a = from->as<ob::SE2StateSpace::StateType>();
  const auto* b = to->as<ob::SE2StateSpace::StateType>();
  const double dx = b->getX() - a->getX();
  const double dy = b->getY() - a->getY();
  const double d = std::sqrt(dx * dx + dy * dy) / rho;
  if (d < 1e-6) return false;  // OMPL's own special case (the same position)
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  constexpr double kBand = 1e-5;
  const auto near_wrap = [&](double x) {
    const double r = x - kTwoPi * std::floor(x / kTwoPi);
    return r < kBand || kTwoPi - r < kBand;
  };
  const double th = std::atan2(dy, dx);
  const double alpha = a->getYaw() - th;
  const double beta = b->getYaw() - th;
  if (near_wrap(alpha) || near_wrap(beta)) return true;
  const double ca = std::cos(alpha);
  const double sa = std::sin(alpha);
  const double cb = std::cos(beta);
  const double sb = std::sin(beta);
  const double c_ab = ca * cb + sa * sb;
  // Words with a straight middle: discriminant, then the two turn angles t and q.
  const auto straight_word = [&](double disc, double t, double q) {
    return std::abs(disc) < kBand || (disc > 0.0 && (near_wrap(t) || near_wrap(q)));
  };
  {  // LSL
    const double theta = std::atan2(cb - ca, d + sa - sb);
    if (straight_word(2.0 + d * d - 2.0 * (c_ab - d * (sa - sb)), theta - alpha, beta - theta)) {
      return true;
    }
  }
  {  // RSR
    const double theta = std::atan2(ca - cb, d - sa + sb);
    if (straight_word(2.0 + d * d - 2.0 * (c_ab - d * (sb - sa)), alpha - theta, theta - beta)) {
      return true;
    }
  }
  {  // RSL
    const double disc = d * d - 2.0 + 2.0 * (c_ab - d * (sa + sb));
    const double p = std::sqrt(std::max(disc, 0.0));
    const double theta = std::atan2(ca + cb, d - sa - sb) - std::atan2(2.0, p);
    if (straight_word(disc, alpha - theta, beta - theta)) return true;
  }
  {  // LSR
    const double disc = -2.0 + d * d + 2.0 * (c_ab + d * (sa + sb));
    const double p = std::sqrt(std::max(disc, 0.0));
    const double theta = std::atan2(-ca - cb, d + sa + sb) - std::atan2(-2.0, p);
    if (straight_word(disc, theta - alpha, theta - beta)) return true;
  }
  // Words of three turns: cos of the middle turn, then t and q.
  const auto turn_word = [&](double c, double theta, bool rlr) {
    if (std::abs(std::abs(c) - 1.0) < kBand) return true;
    if (std::abs(c) >= 1.0) return false;
    const double p = kTwoPi - std::acos(c);
    const double t = rlr ? alpha - theta + 0.5 * p : theta - alpha + 0.5 * p;
    const double q = rlr ? alpha - beta - t + p : beta - alpha - t + p;
    return near_wrap(t) || near_wrap(q);
  };
  if (turn_word(0.125 * (6.0 - d * d + 2.0 * (c_ab + d * (sa - sb))),
                std::atan2(ca - cb, d - sa + sb), true)) {
    return true;
  }
  return turn_word(0.125 * (6.0 - d * d + 2.0 * (c_ab - d * (sa - sb))),
                   std::atan2(cb - ca, d + sa - sb), false);
}

class SafeDubinsStateSpace : public ob::DubinsStateSpace {
 public:
  explicit SafeDubinsStateSpace(double rho) : ob::DubinsStateSpace(rho), rho_m_(rho) {}

  // `to`, or a copy turned off a path-type boundary in `scratch`.
  const ob::State* Safe(const ob::State* from, const ob::State* to, ob::State* scratch) const {
    if (!NearDubinsBoundary(from, to, rho_m_)) return to;
    copyState(scratch, to);
    auto* s = scratch->as<StateType>();
    const auto* f = from->as<StateType>();
    const auto* t = to->as<StateType>();
    // Rotate the second pose about the first by delta (alpha and beta change by -delta) and
    // turn it by 2 delta (beta changes by +delta on the whole).
    for (int k = 1; k <= 16 && NearDubinsBoundary(from, scratch, rho_m_); ++k) {
      const double delta = (k % 2 == 1 ? 1.0 : -1.0) * 1e-4 * ((k + 1) / 2);
      const double c = std::cos(delta);
      const double sn = std::sin(delta);
      const double rx = t->getX() - f->getX();
      const double ry = t->getY() - f->getY();
      s->setXY(f->getX() + c * rx - sn * ry, f->getY() + sn * rx + c * ry);
      s->setYaw(std::remainder(t->getYaw() + 2.0 * delta, 2.0 * std::numbers::pi));
    }
    return scratch;
  }
  double distance(const ob::State* a, const ob::State* b) const override {
    if (!NearDubinsBoundary(a, b, rho_m_)) return ob::DubinsStateSpace::distance(a, b);
    ob::State* scratch = allocState();
    const double d = ob::DubinsStateSpace::distance(a, Safe(a, b, scratch));
    freeState(scratch);
    return d;
  }
  void interpolate(const ob::State* from, const ob::State* to, double t,
                   ob::State* state) const override {
    bool first_time = true;
    DubinsPath path;
    interpolate(from, to, t, first_time, path, state);
  }
  void interpolate(const ob::State* from, const ob::State* to, double t, bool& first_time,
                   DubinsPath& path, ob::State* state) const override {
    if (!first_time || !NearDubinsBoundary(from, to, rho_m_)) {
      ob::DubinsStateSpace::interpolate(from, to, t, first_time, path, state);
      return;
    }
    ob::State* scratch = allocState();
    ob::DubinsStateSpace::interpolate(from, Safe(from, to, scratch), t, first_time, path, state);
    freeState(scratch);
  }

 private:
  double rho_m_;
};

// Checks a Dubins motion at states check_step apart along one cached curve (as OMPL's
// DubinsMotionValidator does, which would call the unguarded formulas).
class SafeDubinsMotionValidator : public ob::MotionValidator {
 public:
  SafeDubinsMotionValidator(const ob::SpaceInformationPtr& si, const SafeDubinsStateSpace* space)
      : ob::MotionValidator(si), space_(space) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    std::pair<ob::State*, double> unused(nullptr, 0.0);
    return checkMotion(s1, s2, unused);
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const unsigned n = si_->getStateSpace()->validSegmentCount(s1, s2);
    bool first = true;
    ob::DubinsStateSpace::DubinsPath path;
    ob::State* test = si_->allocState();
    bool ok = true;
    for (unsigned i = 1; i <= n; ++i) {
      space_->interpolate(s1, s2, static_cast<double>(i) / n, first, path, test);
      if (!si_->isValid(test)) {
        ok = false;
        last_valid.second = static_cast<double>(i - 1) / n;
        if (last_valid.first != nullptr) {
          space_->interpolate(s1, s2, last_valid.second, first, path, last_valid.first);
        }
        break;
      }
    }
    si_->freeState(test);
    ++(ok ? valid_ : invalid_);
    return ok;
  }

 private:
  const SafeDubinsStateSpace* space_;
};

// RRT* and the simplifier with their own generators seeded per plan (OMPL seeds them from the
// process-wide sequence otherwise, so a plan would depend on how many came before it).
class SeededRrtStar : public og::RRTstar {
 public:
  SeededRrtStar(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTstar(si) {
    rng_.setLocalSeed(seed);
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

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

core::StatusOr<std::vector<PathPose>> PlanOmpl(const PathPose& start, const PathPose& goal,
                                               const Costmap2d& grid, const ObstacleField& field,
                                               const LocalPlanner::Options& o) {
  auto space = std::make_shared<SafeDubinsStateSpace>(o.turning_radius_m);
  // Samples within ompl_bounds_margin_m of the box around start and goal, inside the costmap.
  const double margin = o.ompl_bounds_margin_m;
  ob::RealVectorBounds bounds(2);
  bounds.setLow(0, std::max(grid.origin_x_m, std::min(start.x_m, goal.x_m) - margin));
  bounds.setHigh(0, std::min(grid.origin_x_m + grid.width * grid.resolution_m,
                             std::max(start.x_m, goal.x_m) + margin));
  bounds.setLow(1, std::max(grid.origin_y_m, std::min(start.y_m, goal.y_m) - margin));
  bounds.setHigh(1, std::min(grid.origin_y_m + grid.height * grid.resolution_m,
                             std::max(start.y_m, goal.y_m) + margin));
  space->setBounds(bounds);
  const std::uint32_t seed = o.seed;
  space->setStateSamplerAllocator([seed](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSe2Sampler>(s, seed);
  });

  og::SimpleSetup setup(space);
  const ob::SpaceInformationPtr& si = setup.getSpaceInformation();
  // Near the start the cushion is relaxed: the robot may already be inside it, and must be
  // able to leave.
  const double relief_radius_m = 0.3;
  setup.setStateValidityChecker([&, si](const ob::State* state) {
    if (!si->satisfiesBounds(state)) return false;
    const auto* s = state->as<ob::SE2StateSpace::StateType>();
    const bool near_start =
        std::hypot(s->getX() - start.x_m, s->getY() - start.y_m) < relief_radius_m;
    const double cushion = near_start ? 0.0 : o.safety_cushion_m;
    return Margin(field, o.footprint, cushion, s->getX(), s->getY(), s->getYaw()) >= 0.0;
  });
  si->setStateValidityCheckingResolution(o.ompl_check_step_m / space->getMaximumExtent());
  // One Dubins curve per motion instead of one per checked state.
  si->setMotionValidator(std::make_shared<SafeDubinsMotionValidator>(si, space.get()));

  ob::ScopedState<ob::SE2StateSpace> start_state(space);
  start_state->setXY(start.x_m, start.y_m);
  start_state->setYaw(start.yaw_rad);
  ob::ScopedState<ob::SE2StateSpace> goal_state(space);
  goal_state->setXY(goal.x_m, goal.y_m);
  goal_state->setYaw(goal.yaw_rad);
  setup.setStartAndGoalStates(start_state, goal_state, o.ompl_goal_tolerance_m);
  auto planner = std::make_shared<SeededRrtStar>(si, o.seed);
  planner->setRange(o.ompl_max_step_m);
  planner->setGoalBias(o.ompl_goal_bias);
  setup.setPlanner(planner);

  ob::PlannerTerminationCondition ptc = ob::timedPlannerTerminationCondition(o.ompl_time_budget_s);
  ob::IterationTerminationCondition iterations(o.ompl_max_iterations);
  if (o.ompl_max_iterations > 0) ptc = ob::plannerOrTerminationCondition(ptc, iterations);
  const ob::PlannerStatus status = setup.solve(ptc);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    return core::NotFoundError(std::string("OMPL found no path (") + status.asString() + ")");
  }
  og::PathGeometric path = setup.getSolutionPath();
  SeededSimplifier simplifier(si, o.seed);
  simplifier.reduceVertices(path);
  simplifier.shortcutPath(path);
  const double length_m = path.length();
  path.interpolate(
      std::max(2U, static_cast<unsigned>(std::ceil(length_m / o.waypoint_spacing_m)) + 1U));
  std::vector<PathPose> out;
  out.reserve(path.getStateCount());
  for (const ob::State* state : path.getStates()) {
    const auto* s = state->as<ob::SE2StateSpace::StateType>();
    out.push_back({s->getX(), s->getY(), s->getYaw()});
  }
  return out;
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

}  // namespace autopilot::planning
