#pragma once
// `autopilot map build --log`: a lidar map of a site from the robot's own LCM log. Each SCAN
// revolution is deskewed along the logged estimate's speed and yaw rate (POSE_ESTIMATE, the
// nearest one at or before the revolution's end), registered by lidar SLAM (LidarSlam) with the
// estimate's motion since the previous revolution as the prior, and the grid drawn from the
// optimised poses. The SLAM starts at the first converged estimate; the finished trajectory is
// then moved rigidly onto the estimate's over the whole drive (its rotation from the headings,
// its translation from the positions, each revolution weighted by the inverse of the
// estimate's variance then), so the map lies in the site's ENU frame where the EKF (GNSS,
// magnetometer, map matching) was surest of the robot.
//
// Units and frames: metres; SCAN ranges from the lidar's centre, angles in base_link's axes;
// poses base_link in the site's ENU frame.
// Edges: revolutions before the first converged estimate, incomplete ones and undecodable
// messages are counted and skipped; a log without both channels is an error.

#include <iosfwd>
#include <string>

namespace autopilot::estimation {

struct LogMapOptions {
  double resolution_m = 0.05;  // The grid's cell edge.
  double max_range_m = 10.0;   // Returns beyond this are dropped (the X4's range).
  double lidar_x_m = 0.12;     // The lidar's centre ahead of base_link ([vehicle] lidar_x_m).
  // The anchor's weights: an estimate surer than this counts as this sure (a filter's std
  // beside a wall is not its error).
  double min_anchor_std_m = 0.05;
  double min_anchor_yaw_std_rad = 0.005;
};

// Writes DIR/map.pgm, DIR/map.yaml and DIR/trajectory.txt ("t_s x y yaw" per revolution used);
// prints counts and times to `out`. Returns 0, or 1 with a message on `out`.
int BuildLogMap(const std::string& log_path, const std::string& out_dir, std::ostream& out,
                const LogMapOptions& options = {});

}  // namespace autopilot::estimation
