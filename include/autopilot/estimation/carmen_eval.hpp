#pragma once
// CARMEN log reading, ICP lidar odometry over a log and the relation error of Kümmerle et al.
// 2009 ("On measuring the accuracy of SLAM algorithms"), for `autopilot eval icp`.
//
// Units and frames: ranges and positions in metres, angles in radians (degrees only in printed
// rotational errors), times in seconds as written in the log (ipc_timestamp). Poses are 2D poses
// of the laser in the log's odometry frame; a relation is pose(t2) in the frame of pose(t1).
// FLASER beams span `fov_rad` centred on the laser's x axis, first beam on the right: an odd
// count end to end (361 at 0.5 deg), an even count at fov / n a beam (180 at 1 deg, -90 to +89).
// The raw odometry is the odom_x odom_y odom_theta fields (some logs write corrected poses in
// x y theta).
// Thread-safety: free functions are reentrant; an IcpOdometry instance is not shared by threads.
// Edges: malformed lines (wrong field count, non-numbers, non-finite values, too many readings,
// over-long lines) are counted and skipped; an empty log gives no poses; a scan with too few
// returns or an invalid ICP match falls back to the odometry increment (counted); relations
// whose times match no scan within the tolerance are counted and left out of the statistics.

#include <cstdint>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/estimation/icp_matcher.hpp"

namespace autopilot::estimation {

// One FLASER line.
struct CarmenScan {
  std::vector<double> ranges_m;  // One per beam, right to left; >= no-return range means none.
  Pose2d laser_pose;             // x y theta fields (laser pose, raw odometry in the MIT log).
  Pose2d odom_pose;              // odom_x odom_y odom_theta fields.
  double ipc_time_s = 0.0;
  double logger_time_s = 0.0;
};

// One ODOM line: ODOM x y theta tv rv accel ipc_timestamp ipc_hostname logger_timestamp.
struct CarmenOdom {
  Pose2d pose;
  double ipc_time_s = 0.0;
};

struct CarmenLog {
  std::vector<CarmenScan> scans;  // In file order.
  std::vector<CarmenOdom> odom;
  int malformed_lines = 0;  // FLASER/ODOM lines that failed to parse, and over-long lines.
  int ignored_lines = 0;    // Comments, blank lines and other message types.
};

struct CarmenParseOptions {
  // Most readings accepted in one FLASER line, [1, 100000]; more is malformed.
  int max_readings = 10000;
  // Longest line accepted, characters, [64, 1e8]; longer lines are skipped unread.
  std::int64_t max_line_chars = 1 << 20;
  // Stop after this many FLASER scans, [0, inf); 0 reads them all.
  int max_scans = 0;

  core::Status Validate() const;
};

// Reads a CARMEN log. Never throws; bad lines are counted in the result.
CarmenLog ParseCarmenLog(std::istream& in, const CarmenParseOptions& options = {});

// One line of a .relations file: t1 t2 x y z roll pitch yaw.
struct Relation {
  double t1_s = 0.0;
  double t2_s = 0.0;
  Pose2d pose;  // pose(t2) in the frame of pose(t1); z, roll and pitch are ignored.
};

struct RelationSet {
  std::vector<Relation> relations;
  int malformed_lines = 0;
};

// Reads a .relations file; blank and '#' lines are skipped, bad lines counted.
RelationSet ParseRelations(std::istream& in);

struct ScanGeometry {
  // Angle covered from first to last beam, rad, (0, 2 pi]. 180 deg for the MIT log's SICK.
  double fov_rad = 3.14159265358979323846;
  // Ranges at or above this are no return (CARMEN writes 81.91), m, (min_range_m, 1000].
  double max_range_m = 50.0;
  // Ranges below this are noise, m, [0, max_range_m).
  double min_range_m = 0.05;

  core::Status Validate() const;
};

// Beam endpoints in the laser frame; no-returns, out-of-range and non-finite ranges dropped.
std::vector<Eigen::Vector2d> ScanToPoints(const CarmenScan& scan, const ScanGeometry& geometry);

// ICP odometry over a sequence of scans: each scan is matched to the key scan with the odometry
// increment as the initial guess, and the poses are accumulated from the first scan's odometry.
class IcpOdometry {
 public:
  struct Options {
    IcpMatcher::Options icp;
    ScanGeometry geometry;
    // A new key scan is taken once the estimate moved this far from the key scan, m, [0, 100].
    // 0 (with key_angle_rad 0) matches every scan to the previous one.
    double key_distance_m = 0.0;
    // ... or turned this much, rad, [0, pi].
    double key_angle_rad = 0.0;
    // Point-to-point ICP on beams 0.5 deg apart stalls near its initial guess (a point slides
    // along a wall without cost), so the key scan is resampled along the polyline of adjacent
    // returns at this spacing, m, [0, 1]; 0 keeps the raw points.
    double key_resample_spacing_m = 0.01;
    // Adjacent returns farther apart than this are not joined, m, (0, 10].
    double key_max_gap_m = 0.2;

    core::Status Validate() const;
  };

  struct Step {
    Pose2d pose;             // Estimated laser pose in the odometry frame of the first scan.
    bool icp_valid = false;  // False: the odometry increment was used.
    std::string reason;      // Why ICP was not used; empty when valid.
  };

  static core::StatusOr<IcpOdometry> Create(const Options& options);

  // Adds the next scan in time order; the first scan returns its own odometry pose.
  Step Add(const CarmenScan& scan);

  int scans() const { return scans_; }
  int fallbacks() const { return fallbacks_; }

 private:
  IcpOdometry(const Options& options, IcpMatcher matcher)
      : options_(options), matcher_(std::move(matcher)) {}

  Options options_;
  IcpMatcher matcher_;
  std::vector<Eigen::Vector2d> key_points_;
  Pose2d key_pose_;        // Estimate at the key scan.
  Pose2d last_pose_;       // Estimate at the previous scan.
  Pose2d last_odom_pose_;  // Odometry at the previous scan.
  int scans_ = 0;
  int fallbacks_ = 0;
};

struct RelationError {
  int used = 0;       // Relations with both times matched.
  int unmatched = 0;  // Relations with a time that matched no pose.
  double trans_mean_m = 0.0;
  double trans_std_m = 0.0;  // Sample standard deviation; 0 with fewer than two relations.
  double rot_mean_deg = 0.0;
  double rot_std_deg = 0.0;
};

// Kümmerle relation error: for each relation, est = pose(i1)^-1 * pose(i2) at the poses whose
// times are closest to t1 and t2 (within `tolerance_s`), err = rel^-1 * est, translational |t|
// and rotational |yaw|. `times_s` and `poses` are parallel; times need not be sorted.
RelationError ComputeRelationError(const std::vector<double>& times_s,
                                   const std::vector<Pose2d>& poses,
                                   const std::vector<Relation>& relations,
                                   double tolerance_s = 1e-3);

struct EvalIcpOptions {
  // "odometry": scan-to-map odometry (ScanToMapOdometry); "scan-to-scan": each scan matched to
  // the previous one (IcpOdometry), the baseline.
  std::string mode = "odometry";
  int max_scans = 0;               // Use the first N scans; 0 = all.
  std::string trajectory_out;      // When set, write "t x y yaw" per scan there.
};

// Reads `clf` and `relations`, runs the lidar odometry of `options.mode` over the log and prints
// the relation error of the estimate and of raw odometry, counters and the time per scan; the
// last line is `icp_trans_m=<mean> icp_rot_deg=<mean> odom_trans_m=<mean> odom_rot_deg=<mean>`.
// Returns 0, or 1 with a message on `out` when a file cannot be read or nothing can be evaluated.
int EvalIcpCarmen(const std::string& clf, const std::string& relations, std::ostream& out,
                  const EvalIcpOptions& options = {});

struct CarmenMapOptions {
  double resolution_m = 0.05;  // The grid's cell edge.
  std::string mode = "slam";   // "slam" or "odometry": which poses the grid is drawn from.
};

// `autopilot map build --carmen`: runs lidar SLAM (or odometry alone) over the log and writes
// DIR/map.pgm + DIR/map.yaml (map_server layout) and DIR/trajectory.txt ("t x y yaw" per scan,
// the poses the grid was drawn from); prints the counts and times. Returns 0, or 1 with a
// message on `out`.
int BuildCarmenMap(const std::string& clf, const std::string& out_dir, std::ostream& out,
                   const CarmenMapOptions& options = {});

}  // namespace autopilot::estimation
