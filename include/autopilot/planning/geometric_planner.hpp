#pragma once
// 2D geometric path planner: a collision-free polyline from start to goal within rectangular
// bounds, over a caller's point validity test, by sampling-based planning (RRT-Connect or RRT*).
//
// Units and frames: metres, in whatever frame the bounds and the validity test use (e.g. the
// local costmap's odom frame). The robot is a point: inflate obstacles in the validity test.
// Thread-safety: Plan() keeps no state between calls; do not call it on one instance from
// several threads at once. The first Create() in the process sets OMPL's process-wide seed and
// silences OMPL's console output; each Plan() also seeds its own sampler with Options::seed, so
// an RRT-Connect plan is the same for the same inputs. RRT* runs until the time limit, so its
// path depends on CPU speed.
// Clock: the time limit is wall-clock time measured inside the library.
// Edges: a start or goal outside the bounds or rejected by the validity test gives
// InvalidArgument; no path found within the time limit gives NotFound. The first waypoint is
// the start and the last is the goal, exactly. Every waypoint passed the validity test, and so
// did points at most `collision_check_resolution_m` apart along each segment: a segment may cut
// a corner, or cross an obstacle thinner than that, by up to half the resolution.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::planning {

// True where the point (x_m, y_m) is free. Called many times per plan; must be cheap and pure.
using PointValidityFn = std::function<bool(double x_m, double y_m)>;

struct Bounds2d {
  double min_x_m = 0.0;
  double min_y_m = 0.0;
  double max_x_m = 0.0;
  double max_y_m = 0.0;
};

class GeometricPlanner {
 public:
  enum class Algorithm {
    kRrtConnect,  // Bidirectional RRT; returns the first path found. Fast, not optimal.
    kRrtStar,     // Asymptotically optimal RRT*; improves the path until the time limit.
  };

  struct Options {
    Algorithm algorithm = Algorithm::kRrtConnect;
    // Planning time limit, s, (0, 60].
    double time_limit_s = 0.5;
    // Longest tree edge, m, [0, 1000]; 0 lets OMPL pick 20 % of the bounds' diagonal.
    double max_step_m = 0.0;
    // Spacing at which segments are checked with the validity test, m, (0, 1].
    double collision_check_resolution_m = 0.02;
    // Remove waypoints a straight, valid segment can skip (greedy, deterministic shortcut).
    bool simplify = true;
    // Largest distance between consecutive output waypoints, m, (0, 1000].
    double max_waypoint_spacing_m = 0.25;
    // Seed of the sampler, any value.
    std::uint32_t seed = 1;

    core::Status Validate() const;
  };

  // Fails with the reason when `options` is invalid.
  static core::StatusOr<GeometricPlanner> Create(const Options& options);

  // Waypoints from `start` to `goal`, each segment valid under `is_free` within `bounds`.
  core::StatusOr<std::vector<Eigen::Vector2d>> Plan(const Eigen::Vector2d& start,
                                                    const Eigen::Vector2d& goal,
                                                    const Bounds2d& bounds,
                                                    const PointValidityFn& is_free) const;

  const Options& options() const { return options_; }

 private:
  explicit GeometricPlanner(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace autopilot::planning
