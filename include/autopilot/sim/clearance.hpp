#pragma once
// The simulator's scoring copy of its world: the least clearance of the car's footprint to
// everything solid (buildings, parked cars, boxes, bins, pedestrians) at the true pose. It is
// how `autopilot sim` scores a mission (min_clearance_m); nothing in the robot reads it.
// Units and frames: ENU `map` frame, metres, seconds of simulated time. Thread-safety: none; one
// owner calls At() with non-decreasing times (the copy's pedestrians walk forward to each).

#include <Eigen/Core>
#include <vector>

#include "autopilot/sim/vehicle.hpp"
#include "autopilot/sim/world.hpp"

namespace autopilot::sim {

class Clearance {
 public:
  Clearance(World world, const VehicleOptions& vehicle);

  // Footprint at the truth pose, the pedestrians at time t_s; capped at 5 m.
  // With yielding pedestrians the copy gives way to the truth pose as the simulator's do (at
  // the caller's rate instead of 100 Hz, so its pedestrians may drift from the simulator's a
  // little).
  double At(double x, double y, double yaw, double t_s, bool yielding, double margin_m,
            double pass_margin_m);
  const World& world() const { return world_; }

 private:
  struct SolidBox {
    std::vector<Eigen::Vector2d> ring;
    Eigen::Vector2d lo, hi;
  };
  World world_;
  VehicleOptions v_;
  std::vector<SolidBox> solids_;
};

}  // namespace autopilot::sim
