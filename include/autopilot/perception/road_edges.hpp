#pragma once
// The road's edges on the ground, from a road mask (the segmentation's) of the camera frame:
// every road pixel with a not-road 4-neighbour, as a point on the ground in base_link, with the
// direction in which the road ends there (which side is road tells a road's left edge from its
// right one). These
// are what the map's drivable-surface outline (mapping::ExtractDrivableEdges) is matched
// against to localise the robot across the way it drives on.
//
// With a registered depth image, a pixel's point is its back-projected depth, and an edge
// counts only where both the road pixel and its not-road neighbour lie on the ground (within
// max_height_m): road against grass is an edge of the surface, road against a car's or a
// person's base is not. Without depth (an empty span) the pixel's ray meets the ground plane
// (PixelToGround), and every boundary counts. Pixels on the image border are never edges (the
// frame cuts the road there, not its edge).
//
// Units and frames: metres, base_link (x forward, y left, z up, origin on the ground); masks
// and depth row-major, camera.width x camera.height. Thread-safety: a pure function.
// Edges: a mask or depth of the wrong size gives no points; depth 0 or non-finite is no return.

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "autopilot/perception/camera_model.hpp"

namespace autopilot::perception {

struct RoadEdgeOptions {
  double min_range_m = 0.6;    // ground distance from the camera's foot, m
  double max_range_m = 6.0;    // farther edges are too coarse at 160x120 (a pixel ~ 6 cm at 6 m)
  double max_height_m = 0.06;  // |z| of a point "on the ground" (with depth), m
};

struct RoadEdgePoints {
  std::vector<Eigen::Vector2d> points;   // on the ground, base_link
  std::vector<Eigen::Vector2d> outward;  // per point, unit: from the road across its edge
};

// A point's outward direction: towards its not-road 4-neighbours' rays on the ground, summed
// (coarse, a pixel step; what counts is which side of the edge the road is on).
RoadEdgePoints FindRoadEdges(const PinholeCamera& camera, std::span<const std::uint8_t> road_mask,
                             std::span<const float> depth_m, const RoadEdgeOptions& options = {});

// The near boundary of what is not road, as obstacle points for the costmap (the thesis treated
// everything that is not road as an obstacle): per image column (every column_step_px), from the
// bottom row up, the first not-road pixel whose ground point is between min_range_m and
// max_range_m. Its point is the back-projected depth dropped onto the ground (a car's side counts
// where it stands), or without depth its ray on the ground plane. Each point carries the
// not-road probability of its pixel (1 - road probability; 1 when no probabilities are given);
// points below min_confidence are left out. Columns that are road up to max_range_m give none.
struct RoadBoundaryOptions {
  double min_range_m = 0.6;     // ground distance from the camera's foot, m
  double max_range_m = 4.0;     // m, > min_range_m
  int column_step_px = 2;       // [1, 64]
  float min_confidence = 0.7F;  // [0, 1]
};

struct RoadBoundaryPoints {
  std::vector<Eigen::Vector2d> points;  // on the ground, base_link
  std::vector<float> confidence;        // per point, the not-road probability, [0, 1]
};

// road_probability: per pixel (as the mask), or empty.
RoadBoundaryPoints FindRoadBoundary(const PinholeCamera& camera,
                                    std::span<const std::uint8_t> road_mask,
                                    std::span<const float> road_probability,
                                    std::span<const float> depth_m,
                                    const RoadBoundaryOptions& options = {});

}  // namespace autopilot::perception
