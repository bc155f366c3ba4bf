#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/spaces/DubinsStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/datastructures/NearestNeighborsSqrtApprox.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <utility>
#include <vector>

#include "local_planner_internal.hpp"

namespace autopilot::planning::local_planner_detail {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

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

// OMPL's default neighbours for a non-metric space (Dubins), with each distance computed once
// per query. The inherited k-nearest sorts with a comparator that computes two Dubins distances
// per comparison: O(n log k) of them per query, most of a plan's time. The same partial sort
// over the same sequence, on the distances cached, orders the neighbours the same way.
template <typename T>
class CachedDistanceNeighbors : public ompl::NearestNeighborsSqrtApprox<T> {
 public:
  void nearestK(const T& data, std::size_t k, std::vector<T>& nbh) const override {
    Sorted(data, [](double) { return true; }, k, nbh);
  }
  void nearestR(const T& data, double radius, std::vector<T>& nbh) const override {
    Sorted(data, [radius](double d) { return d <= radius; }, 0, nbh);
  }

 private:
  // The elements `keep` accepts by distance, sorted by it; k > 0: only the k nearest.
  template <typename Keep>
  void Sorted(const T& data, Keep keep, std::size_t k, std::vector<T>& nbh) const {
    std::vector<std::pair<double, T>> by;
    by.reserve(this->data_.size());
    for (const T& d : this->data_) {
      const double dist = this->distFun_(d, data);
      if (keep(dist)) by.emplace_back(dist, d);
    }
    const auto closer = [](const std::pair<double, T>& a, const std::pair<double, T>& b) {
      return a.first < b.first;
    };
    if (k > 0 && by.size() > k) {
      std::partial_sort(by.begin(), by.begin() + static_cast<std::ptrdiff_t>(k), by.end(), closer);
      by.resize(k);
    } else {
      std::sort(by.begin(), by.end(), closer);
    }
    nbh.clear();
    for (const auto& e : by) nbh.push_back(e.second);
  }
};

// RRT* and the simplifier with their own generators seeded per plan (OMPL seeds them from the
// process-wide sequence otherwise, so a plan would depend on how many came before it).
class SeededRrtStar : public og::RRTstar {
 public:
  SeededRrtStar(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTstar(si) {
    rng_.setLocalSeed(seed);
    setNearestNeighbors<CachedDistanceNeighbors>();
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

}  // namespace

void InitOmplOnce(std::uint32_t seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);  // results carry the reasons
    ompl::RNG::setSeed(seed);
  });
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

}  // namespace autopilot::planning::local_planner_detail
