#pragma once
// Corners of a route rounded into circular arcs, so the path a car is asked to follow is one it
// can drive: a pure-pursuit car on a polyline cuts every corner by a fraction of its
// look-ahead, onto the kerb of the inner side; on the arc it stays within centimetres of it.
//
// Nearly collinear runs (within 1 degree) are merged first, so a densified route's corners are
// found; each remaining corner gets the arc of `radius_m` tangent to both legs, smaller where
// half of a leg is shorter than the tangent length, sampled every `step_m`. The arc keeps
// inside the corner, radius_m * (1 / cos(turn / 2) - 1) from the vertex at most (0.41 r for a
// right angle). Units: metres, any frame. Thread-safety: a pure function. Edges: fewer than 3
// points, or a non-positive radius, return the input unchanged.

#include <Eigen/Core>
#include <vector>

namespace autopilot::planning {

std::vector<Eigen::Vector2d> RoundCorners(const std::vector<Eigen::Vector2d>& line, double radius_m,
                                          double step_m = 0.1);

}  // namespace autopilot::planning
