#pragma once
// Map-relative localisation: a lidar scan matched against the map's building walls gives the
// robot's absolute pose where the GNSS cannot (its 2.5 m CEP bias, multipath beside the very
// walls the lidar sees). Correlative scan matching (Olson 2009): the walls near the prior are
// drawn into a distance field (OpenCV distanceTransform, `resolution_m` cells); every pose of a
// grid around the prior (`search_radius_m`, `yaw_window_rad`) is scored by the mean likelihood
// exp(-d^2 / 2 sigma^2) of the scan's points, d their distance to the nearest wall; the best is
// refined on a grid of one cell. Points on things the map lacks (cars, bins, people) score ~0 at
// every pose and only dilute the score. The buildings are solid: no pose inside one matches
// (`solid_buildings`).
//
// The covariance comes from the score landscape: the spread of every pose scoring within
// `ambiguity_fraction` of the best, plus the grid's own quantisation. A corner pins x, y and
// yaw; a lone wall leaves the direction along it loose (metres), which is what the EKF needs to
// correct only what the walls show; the pose moves from the prior along the pinned directions
// only (along a loose one the best is an arbitrary pick among equals). Too few points near a
// wall after the match, a landscape that pins no direction (parallel walls, a repeating
// facade), a best against the search window's edge in a pinned direction (the optimum may
// lie beyond), or a best from which the scan's beams pass through the walls the map puts in
// front of it (`max_seen_through_fraction`: something the map lacks, fitted to a wall) is no
// match, with the reason.
//
// The walls are the map's outlines, or the occupied cells of a lidar map of the site, or the
// lidar map where it has seen and the outlines beyond it (see Create's lidar_map).
//
// Units and frames: metres, radians; walls in the site's ENU map frame, scan points in
// base_link (x forward, y left) at one time, the prior and the result base_link in map.
// Thread-safety: Match() is const; one instance may serve several threads. Cost: one distance
// field of (2 (search_radius_m + max_range_m) / resolution_m)^2 cells and
// (2 search_radius_m / search_step_m + 1)^2 x yaw steps x points lookups; ~10 ms here for the
// defaults and 200 points (the window widened by an uncertain prior costs more). Edges: non-finite
// points are dropped, a non-finite prior is an invalid match; never throws.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/estimation/icp_matcher.hpp"

namespace autopilot::estimation {

struct MapMatch {
  bool valid = false;
  std::string reason;                                        // why not, when !valid
  Pose2d pose;                                               // base_link in map
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // x, y, yaw
  double score = 0.0;     // mean point likelihood at the pose, [0, 1]
  int points = 0;         // scan points used
  int inliers = 0;        // of them, within inlier_distance_m of a wall at the pose
  double offset_m = 0.0;  // distance of the pose from the prior
};

// A lidar map as the matcher reads it: each cell unknown, free or occupied, row-major from the
// bottom row (mapping::OccupancyGrid::CellClasses, the same values; map_server's PGM has the
// top row first).
struct LidarWallMap {
  enum Cell : std::uint8_t { kUnknown = 0, kFree = 1, kOccupied = 2 };
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // lower-left corner of cell (0, 0), map frame
  double cell_m = 0.05;
  int width = 0;  // 0: no map
  int height = 0;
  std::vector<std::uint8_t> cells;  // width x height
};

class MapMatcher {
 public:
  struct Options {
    double resolution_m = 0.05;    // distance field cell, [0.01, 0.5]
    double search_radius_m = 6.0;  // translation window half-width, (0, 30]
    // A prior less certain than that widens the window to prior_sigmas x its position std
    // (Match's prior_stddev_m), at most max_search_radius_m [search_radius_m, 30]: the first
    // fixes beside a building, multipath 10 m off while the filter claims 4 m, still find the
    // walls and the way the car stands at. Each doubling of the window quadruples the cost.
    double prior_sigmas = 3.0;  // [0, 10]; 0: the window is always search_radius_m
    double max_search_radius_m = 12.0;
    double search_step_m = 0.2;         // coarse translation step, [resolution_m, 2]
    double yaw_window_rad = 0.06;       // yaw window half-width, [0, 1]
    double yaw_step_rad = 0.015;        // coarse yaw step, (0, 0.5]
    double sigma_m = 0.15;              // point likelihood width, (0, 2]
    double inlier_distance_m = 0.2;     // (0, 2]
    int min_inliers = 40;               // [3, 100000]
    double min_inlier_fraction = 0.25;  // of the points used, [0, 1]
    double min_range_m = 0.2;           // scan points used: this far ...
    double max_range_m = 10.0;          // ... to this, (min_range_m, 100]
    int max_points = 200;               // evenly decimated to at most this, [10, 100000]
    double ambiguity_fraction = 0.9;    // poses within this of the best score, (0, 1)
    double max_stddev_m = 3.0;          // wider landscape: no match, (0, 100]
    // With areas and outward directions: the probes each side of a point, (0, 2] m.
    double side_probe_m = 0.3;
    // Without areas the rings are buildings, solid: a pose more than building_margin_m inside
    // one (an outline drawn that much too wide still holds the true pose) scores nothing. A
    // wall then never matches its building's far face seen from inside (a square gatehouse's
    // west face matched as its east one, the pose 8 m off inside it). false: thin walls.
    bool solid_buildings = true;
    double building_margin_m = 0.3;  // [0, 2]
    // Without areas, the best pose is checked against what the map says the lidar must see
    // from it: on each 1-degree beam with a mapped wall within seen_through_reach x
    // max_range_m, a return within seen_through_tolerance_m (or 5 % of the range) of the wall
    // confirms it, a nearer one is an obstacle in front of it, and a farther one or none means
    // the beam went through the wall. More than this fraction seen through: no match. A parked
    // box's corner fits a building's corner perfectly, but from that pose the building's faces
    // run on for metres where the scan saw nothing (a 7 m jump on the campaign before this).
    double max_seen_through_fraction = 0.3;  // (0, 1]; 1 turns the check off
    double seen_through_reach = 0.8;         // (0, 1]
    double seen_through_tolerance_m = 0.3;   // (0, 2]
    // The coarse search scores candidate by candidate, point by point, as written (the reference
    // the tests and the bench compare with) instead of point by point over rows of candidates.
    // Both add the same terms in the same order: the scores are equal to the bit.
    bool reference_search = false;
    core::Status Validate() const;
  };
  // For the road's edges seen by the camera (perception::RoadEdgePoints) against the map's
  // drivable-surface outline (mapping::ExtractDrivableEdges): coarser points than a lidar's
  // on walls (a 160x120 pixel is ~5 cm across at 5 m), fewer (about one per image row and
  // edge), out to the depth camera's 8 m.
  static Options RoadEdgeOptions();

  // `walls`: closed rings (building outlines), map frame. `area_depth` empty, or one nesting
  // depth per ring (mapping::DrivableEdges::depth: even, the area is inside the ring; odd, a
  // hole): the rings then bound areas, and Match() can tell their sides apart.
  // `lidar_map` (without areas; `walls` may then be empty): a lidar map of the site
  // (`autopilot map build`). Where it has seen, free or occupied, its occupied cells are the
  // walls and the outlines there count for nothing (neither their walls nor their solid
  // insides); beyond what it saw the outlines hold. So a site whose outlines are off or lack
  // what stands there is matched against what the lidar saw, and a map of part of a site
  // leaves the rest to the outlines. An occupied cell is a wall only where it faces a free one
  // (among its 8 neighbours), at its centre, or at its back edge where the wall goes on behind
  // it: a wall the grid drew two or three cells thick (range noise, poses a little off) then
  // matches on one line at about its surface, not anywhere across its thickness, which would
  // leave the pose loose by that much and biased to whichever side the search meets first.
  static core::StatusOr<MapMatcher> Create(std::vector<std::vector<Eigen::Vector2d>> walls,
                                           const Options& options,
                                           std::vector<int> area_depth = {},
                                           LidarWallMap lidar_map = {});

  // `outward` (optional, with areas): per point, the unit direction in base_link in which the
  // area ends there (perception::FindRoadEdges). A point then scores only where the probe
  // side_probe_m behind it lies inside an area and the one ahead outside: the road's left
  // edge never matches the map's right one, a mirror pose across the way scores nothing.
  // `prior_stddev_m`: the prior's position std (the larger axis), which sizes the window
  // (Options::prior_sigmas); 0 keeps search_radius_m.
  MapMatch Match(const std::vector<Eigen::Vector2d>& scan, const Pose2d& prior,
                 const std::vector<Eigen::Vector2d>* outward = nullptr,
                 double prior_stddev_m = 0.0) const;
  // The translation window's half-width Match uses for a prior with this position std.
  double SearchRadius(double prior_stddev_m) const;

  std::size_t wall_count() const { return segments_.size(); }
  bool has_lidar_map() const { return lidar_.width > 0; }
  const Options& options() const { return options_; }

 private:
  struct Segment {
    Eigen::Vector2d a, b;
  };
  MapMatcher(std::vector<Segment> segments, LidarWallMap lidar,
             std::vector<Eigen::Vector2d> faces, const Options& options,
             std::vector<std::vector<Eigen::Vector2d>> areas, std::vector<int> area_depth,
             std::vector<std::vector<Eigen::Vector2d>> solids)
      : segments_(std::move(segments)),
        lidar_(std::move(lidar)),
        faces_(std::move(faces)),
        options_(options),
        areas_(std::move(areas)),
        area_depth_(std::move(area_depth)),
        solids_(std::move(solids)) {}
  std::vector<Segment> segments_;
  LidarWallMap lidar_;                 // what it saw: unknown or not
  std::vector<Eigen::Vector2d> faces_;  // its wall points, sorted by x
  Options options_;
  std::vector<std::vector<Eigen::Vector2d>> areas_;  // the rings again, when they bound areas
  std::vector<int> area_depth_;
  std::vector<std::vector<Eigen::Vector2d>> solids_;  // the rings again, when they are solid
};

}  // namespace autopilot::estimation
