#include "autopilot/planning/geometric_planner.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorBounds.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

namespace autopilot::planning {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

bool InRange(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

std::string Format(const Eigen::Vector2d& p) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "(%.2f, %.2f)", p.x(), p.y());
  return buffer;
}

// OMPL's global seed can be set once per process, before any of its generators exist; later
// calls are ignored with an error message. The first planner created sets it.
void InitOmplOnce(std::uint32_t seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);  // Results carry the reasons; no console I/O.
    ompl::RNG::setSeed(seed);
  });
}

// Uniform sampler with its own seed, so a plan does not depend on the plans before it.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

Eigen::Vector2d ToEigen(const ob::State* state) {
  const auto* s = state->as<ob::RealVectorStateSpace::StateType>();
  return {s->values[0], s->values[1]};
}

bool Inside(const Bounds2d& b, const Eigen::Vector2d& p) {
  return p.allFinite() && p.x() >= b.min_x_m && p.x() <= b.max_x_m && p.y() >= b.min_y_m &&
         p.y() <= b.max_y_m;
}

core::Status CheckEndpoint(const char* name, const Eigen::Vector2d& p, const Bounds2d& bounds,
                           const PointValidityFn& is_free) {
  if (!Inside(bounds, p)) {
    return core::InvalidArgumentError(std::string(name) + " " + Format(p) +
                                      " is invalid: outside the bounds");
  }
  if (!is_free(p.x(), p.y())) {
    return core::InvalidArgumentError(std::string(name) + " " + Format(p) +
                                      " is invalid: not free");
  }
  return core::Status::Ok();
}

// The point num / den along a -> b, computed from the lexicographically smaller end so that a
// segment checked in either direction yields bit-identical points.
Eigen::Vector2d Lerp(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int num, int den) {
  if (b.x() < a.x() || (b.x() == a.x() && b.y() < a.y())) return Lerp(b, a, den - num, den);
  return a + (b - a) * (static_cast<double>(num) / den);
}

// Pieces a segment is cut into so that no output waypoint spacing exceeds spacing_m.
int WaypointPieces(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double spacing_m) {
  return std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing_m)));
}

// The one segment test used by the planner, the shortcut and the output: the points at k / m
// along a -> b, with m a multiple of the waypoint pieces so every output waypoint is among them,
// and consecutive points at most resolution_m apart. Returns the fraction of the last free
// point before the first blocked one, or 1 when the whole segment is free.
class SegmentChecker {
 public:
  SegmentChecker(const Bounds2d& bounds, const PointValidityFn& is_free, double resolution_m,
                 double spacing_m)
      : bounds_(bounds), is_free_(is_free), resolution_m_(resolution_m), spacing_m_(spacing_m) {}

  bool PointFree(const Eigen::Vector2d& p) const {
    return Inside(bounds_, p) && is_free_(p.x(), p.y());
  }

  double FreeFraction(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    const int pieces = WaypointPieces(a, b, spacing_m_);
    const double piece_m = (b - a).norm() / pieces;
    const int per_piece = std::max(1, static_cast<int>(std::ceil(piece_m / resolution_m_)));
    const int m = pieces * per_piece;
    for (int k = 1; k <= m; ++k) {
      if (!PointFree(Lerp(a, b, k, m))) return static_cast<double>(k - 1) / m;
    }
    return 1.0;
  }

  bool SegmentFree(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
    return FreeFraction(a, b) == 1.0;
  }

 private:
  Bounds2d bounds_;
  const PointValidityFn& is_free_;
  double resolution_m_;
  double spacing_m_;
};

// Lets OMPL check edges with SegmentChecker instead of its own discretisation.
class SegmentMotionValidator : public ob::MotionValidator {
 public:
  SegmentMotionValidator(const ob::SpaceInformationPtr& si, const SegmentChecker& checker)
      : ob::MotionValidator(si), checker_(checker) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool free = checker_.SegmentFree(ToEigen(s1), ToEigen(s2));
    ++(free ? valid_ : invalid_);
    return free;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const Eigen::Vector2d a = ToEigen(s1);
    const Eigen::Vector2d b = ToEigen(s2);
    const double fraction = checker_.FreeFraction(a, b);
    const bool free = fraction == 1.0;
    if (!free) {
      last_valid.second = fraction;
      if (last_valid.first != nullptr) {
        auto* out = last_valid.first->as<ob::RealVectorStateSpace::StateType>();
        const Eigen::Vector2d p = a + (b - a) * fraction;
        out->values[0] = p.x();
        out->values[1] = p.y();
      }
    }
    ++(free ? valid_ : invalid_);
    return free;
  }

 private:
  const SegmentChecker& checker_;
};

// Greedy shortcut: from each kept waypoint, jump to the farthest later one reachable by a
// free straight segment. Deterministic, unlike OMPL's randomised PathSimplifier.
std::vector<Eigen::Vector2d> Shortcut(const std::vector<Eigen::Vector2d>& path,
                                      const SegmentChecker& checker) {
  if (path.size() <= 2) return path;
  std::vector<Eigen::Vector2d> out = {path.front()};
  size_t i = 0;
  while (i + 1 < path.size()) {
    size_t next = i + 1;  // The planner's own edge passed the same check.
    for (size_t j = path.size() - 1; j > i + 1; --j) {
      if (checker.SegmentFree(path[i], path[j])) {
        next = j;
        break;
      }
    }
    out.push_back(path[next]);
    i = next;
  }
  return out;
}

// Cuts each segment into equal pieces no longer than spacing_m; the new points are exactly
// (bit for bit) among those SegmentChecker tested, since k / pieces == k * per_piece / m.
std::vector<Eigen::Vector2d> Densify(const std::vector<Eigen::Vector2d>& path, double spacing_m) {
  std::vector<Eigen::Vector2d> out;
  if (path.empty()) return out;
  out.push_back(path.front());
  for (size_t i = 1; i < path.size(); ++i) {
    const Eigen::Vector2d& a = path[i - 1];
    const Eigen::Vector2d& b = path[i];
    const int pieces = WaypointPieces(a, b, spacing_m);
    for (int k = 1; k < pieces; ++k) {
      out.push_back(Lerp(a, b, k, pieces));
    }
    out.push_back(b);
  }
  return out;
}

}  // namespace

core::Status GeometricPlanner::Options::Validate() const {
  if (!InRange(time_limit_s, 1e-6, 60.0)) {
    return core::InvalidArgumentError("time_limit_s must be in (0, 60], got " +
                                      std::to_string(time_limit_s));
  }
  if (!InRange(max_step_m, 0.0, 1000.0)) {
    return core::InvalidArgumentError("max_step_m must be in [0, 1000], got " +
                                      std::to_string(max_step_m));
  }
  if (!InRange(collision_check_resolution_m, 1e-6, 1.0)) {
    return core::InvalidArgumentError("collision_check_resolution_m must be in (0, 1], got " +
                                      std::to_string(collision_check_resolution_m));
  }
  if (!InRange(max_waypoint_spacing_m, 1e-6, 1000.0)) {
    return core::InvalidArgumentError("max_waypoint_spacing_m must be in (0, 1000], got " +
                                      std::to_string(max_waypoint_spacing_m));
  }
  return core::Status::Ok();
}

core::StatusOr<GeometricPlanner> GeometricPlanner::Create(const Options& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  InitOmplOnce(options.seed);
  return GeometricPlanner(options);
}

core::StatusOr<std::vector<Eigen::Vector2d>> GeometricPlanner::Plan(
    const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const Bounds2d& bounds,
    const PointValidityFn& is_free) const {
  if (!is_free) return core::InvalidArgumentError("no validity function given");
  if (!std::isfinite(bounds.min_x_m) || !std::isfinite(bounds.max_x_m) ||
      !std::isfinite(bounds.min_y_m) || !std::isfinite(bounds.max_y_m) ||
      !(bounds.min_x_m < bounds.max_x_m) || !(bounds.min_y_m < bounds.max_y_m)) {
    return core::InvalidArgumentError("bounds must be finite with min < max");
  }
  AUTOPILOT_RETURN_IF_ERROR(CheckEndpoint("start", start, bounds, is_free));
  AUTOPILOT_RETURN_IF_ERROR(CheckEndpoint("goal", goal, bounds, is_free));
  if ((goal - start).norm() == 0.0) return std::vector<Eigen::Vector2d>{start};

  auto space = std::make_shared<ob::RealVectorStateSpace>(2);
  ob::RealVectorBounds ompl_bounds(2);
  ompl_bounds.setLow(0, bounds.min_x_m);
  ompl_bounds.setHigh(0, bounds.max_x_m);
  ompl_bounds.setLow(1, bounds.min_y_m);
  ompl_bounds.setHigh(1, bounds.max_y_m);
  space->setBounds(ompl_bounds);
  const std::uint32_t seed = options_.seed;
  space->setStateSamplerAllocator([seed](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, seed);
  });

  const SegmentChecker checker(bounds, is_free, options_.collision_check_resolution_m,
                               options_.max_waypoint_spacing_m);
  og::SimpleSetup setup(space);
  const ob::SpaceInformationPtr& si = setup.getSpaceInformation();
  setup.setStateValidityChecker(
      [&checker](const ob::State* state) { return checker.PointFree(ToEigen(state)); });
  si->setMotionValidator(std::make_shared<SegmentMotionValidator>(si, checker));

  ob::ScopedState<ob::RealVectorStateSpace> start_state(space);
  ob::ScopedState<ob::RealVectorStateSpace> goal_state(space);
  start_state[0] = start.x();
  start_state[1] = start.y();
  goal_state[0] = goal.x();
  goal_state[1] = goal.y();
  setup.setStartAndGoalStates(start_state, goal_state);

  if (options_.algorithm == Algorithm::kRrtConnect) {
    auto planner = std::make_shared<og::RRTConnect>(si);
    if (options_.max_step_m > 0.0) planner->setRange(options_.max_step_m);
    setup.setPlanner(planner);
  } else {
    auto planner = std::make_shared<og::RRTstar>(si);
    if (options_.max_step_m > 0.0) planner->setRange(options_.max_step_m);
    setup.setPlanner(planner);
  }

  const ob::PlannerStatus status = setup.solve(options_.time_limit_s);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    char limit[32];
    std::snprintf(limit, sizeof(limit), "%.2f", options_.time_limit_s);
    return core::NotFoundError("no path from " + Format(start) + " to " + Format(goal) +
                               " within " + limit + " s");
  }

  std::vector<Eigen::Vector2d> path;
  for (const ob::State* state : setup.getSolutionPath().getStates()) {
    path.push_back(ToEigen(state));
  }
  // The planner's end states equal start and goal up to its goal tolerance; make them exact.
  path.front() = start;
  path.back() = goal;
  if (options_.simplify) path = Shortcut(path, checker);
  return Densify(path, options_.max_waypoint_spacing_m);
}

}  // namespace autopilot::planning
