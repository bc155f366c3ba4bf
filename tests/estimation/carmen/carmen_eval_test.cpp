#include "autopilot/estimation/carmen_eval.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../synthetic_world.hpp"

namespace autopilot::estimation {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kBeams = 361;
constexpr double kNoReturnM = 81.91;

using testing::AddBox;
using testing::RayCast;
using testing::Segment;

std::vector<Segment> World() { return testing::Room(); }


struct Synthetic {
  std::string clf;
  std::string relations;
  std::vector<Pose2d> truth;
  std::vector<double> times_s;
};

// A 2.9 m radius arc at 0.5 m/s, 10 Hz scans with 1 cm range noise, odometry with
// a 10 % scale error, 4 mm/step side slip and 0.4 deg/step yaw drift. Relations from ground truth:
// steps of 1 and 5. `blind_scan` (if >= 0) is written with no returns at all.
// `beams` even: 1 deg beams from -90 to +89 deg as the Freiburg logs write them, and every
// tenth beam a max-range reading. `corrected` writes the true pose in the x y theta fields.
Synthetic MakeSynthetic(int scans, int blind_scan, int beams = kBeams, bool corrected = false) {
  const std::vector<Segment> world = World();
  std::mt19937 rng(7);
  std::normal_distribution<double> range_noise(0.0, 0.01);
  Synthetic syn;
  std::ostringstream clf;
  clf << "# synthetic CARMEN log written by carmen_eval_test\n";
  clf << "PARAM robot_front_laser_max 30.0 nohost 0.0\n";
  Pose2d truth{-4.0, -1.36, 0.0};  // Circles (-4, 1.5) clear of every box.
  Pose2d odom = truth;
  for (int k = 0; k < scans; ++k) {
    const double t_s = 1134864600.0 + 0.1 * k;
    if (k > 0) {
      const double turn_rad = 0.0175;
      const Pose2d step{0.05, 0.0, turn_rad};
      truth = Compose(truth, step);
      odom = Compose(odom, Pose2d{0.05 * 1.1, 0.004, turn_rad + 0.4 * kPi / 180.0});
    }
    syn.truth.push_back(truth);
    syn.times_s.push_back(t_s);
    clf << "FLASER " << beams;
    char buf[128];
    const int intervals = beams % 2 == 1 ? beams - 1 : beams;
    for (int i = 0; i < beams; ++i) {
      const double a = truth.yaw_rad - kPi / 2 + kPi * i / intervals;
      double r = RayCast(world, {truth.x_m, truth.y_m}, a);
      r = (k == blind_scan || !(r < 30.0)) ? kNoReturnM : r + range_noise(rng);
      if (beams % 2 == 0 && i % 10 == 0) r = 80.0;  // Max range: no return either.
      std::snprintf(buf, sizeof buf, " %.3f", r);
      clf << buf;
    }
    const Pose2d& fields = corrected ? truth : odom;
    std::snprintf(buf, sizeof buf, " %.6f %.6f %.6f %.6f %.6f %.6f %.6f nohost %.6f\n", fields.x_m,
                  fields.y_m, fields.yaw_rad, odom.x_m, odom.y_m, odom.yaw_rad, t_s, t_s - 1e9);
    clf << buf;
  }
  std::ostringstream rel;
  for (int gap : {1, 5}) {
    for (int k = 0; k + gap < scans; k += gap) {
      const Pose2d r = Between(syn.truth[static_cast<std::size_t>(k)],
                               syn.truth[static_cast<std::size_t>(k + gap)]);
      char buf[256];
      std::snprintf(buf, sizeof buf, "%.5f %.5f %.5f %.5f 0.00000 0.00000 0.00000 %.5f\n",
                    syn.times_s[static_cast<std::size_t>(k)],
                    syn.times_s[static_cast<std::size_t>(k + gap)], r.x_m, r.y_m, r.yaw_rad);
      rel << buf;
    }
  }
  syn.clf = clf.str();
  syn.relations = rel.str();
  return syn;
}

std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

// Parses "k1=v1 k2=v2 ..." of the last line.
double Figure(const std::string& out, const std::string& key) {
  const std::size_t last = out.rfind('\n', out.size() - 2);
  const std::string line = out.substr(last == std::string::npos ? 0 : last + 1);
  const std::size_t at = line.find(key + "=");
  if (at == std::string::npos) return std::nan("");
  return std::stod(line.substr(at + key.size() + 1));
}

TEST(PoseAlgebra, BetweenInvertsCompose) {
  const Pose2d a{1.0, -2.0, 2.5};
  const Pose2d b{-0.3, 4.0, -2.9};
  const Pose2d c = Compose(a, Between(a, b));
  EXPECT_NEAR(c.x_m, b.x_m, 1e-12);
  EXPECT_NEAR(c.y_m, b.y_m, 1e-12);
  EXPECT_NEAR(c.yaw_rad, b.yaw_rad, 1e-12);
  const Pose2d d = Between(Pose2d{1.0, 1.0, kPi / 2}, Pose2d{1.0, 3.0, kPi / 2});
  EXPECT_NEAR(d.x_m, 2.0, 1e-12);
  EXPECT_NEAR(d.y_m, 0.0, 1e-12);
}

TEST(ParseCarmenLog, ReadsGoodLinesAndCountsBadOnes) {
  const std::string text =
      "# comment\n"
      "PARAM a b\n"
      "FLASER 3 1.0 2.0 81.91 0.1 0.2 0.3 0.4 0.5 0.6 100.25 host 7.5\n"
      "FLASER 3 1.0 2.0 0.1 0.2 0.3 0.4 0.5 0.6 100.25 host 7.5\n"      // One range short.
      "FLASER 3 1.0 nan 3.0 0.1 0.2 0.3 0.4 0.5 0.6 100.25 host 7.5\n"  // Non-finite.
      "FLASER 3 1.0 2x0 3.0 0.1 0.2 0.3 0.4 0.5 0.6 100.25 host 7.5\n"  // Not a number.
      "FLASER 999999999 1.0\n"                                          // Too many readings.
      "FLASER -1 0.1 0.2 0.3 0.4 0.5 0.6 100.25 host 7.5\n"             // Negative count.
      "ODOM 1.0 2.0 0.5 0.3 0.1 0.0 101.5 host 8.0\n"
      "ODOM 1.0 2.0\n"
      "\n"
      "FLASER 1 4.0 1 2 3 4 5 6 102.0 host 9.0";  // Last line without a newline.
  std::istringstream in(text);
  const CarmenLog log = ParseCarmenLog(in);
  ASSERT_EQ(log.scans.size(), 2u);
  EXPECT_EQ(log.malformed_lines, 6);
  EXPECT_EQ(log.ignored_lines, 3);
  ASSERT_EQ(log.odom.size(), 1u);
  EXPECT_DOUBLE_EQ(log.odom[0].ipc_time_s, 101.5);
  EXPECT_DOUBLE_EQ(log.odom[0].pose.yaw_rad, 0.5);
  const CarmenScan& s = log.scans[0];
  ASSERT_EQ(s.ranges_m.size(), 3u);
  EXPECT_DOUBLE_EQ(s.ranges_m[2], 81.91);
  EXPECT_DOUBLE_EQ(s.laser_pose.yaw_rad, 0.3);
  EXPECT_DOUBLE_EQ(s.odom_pose.x_m, 0.4);
  EXPECT_DOUBLE_EQ(s.ipc_time_s, 100.25);
  EXPECT_DOUBLE_EQ(s.logger_time_s, 7.5);
  EXPECT_DOUBLE_EQ(log.scans[1].ipc_time_s, 102.0);
}

TEST(ParseCarmenLog, SkipsOverlongLinesAndStopsAtMaxScans) {
  std::string text = "FLASER 1 " + std::string(5000, '1') + " 1 2 3 4 5 6 7 h 8\n";
  for (int i = 0; i < 5; ++i) text += "FLASER 1 4.0 1 2 3 4 5 6 102.0 host 9.0\n";
  CarmenParseOptions options;
  options.max_line_chars = 1000;
  options.max_scans = 3;
  ASSERT_TRUE(options.Validate().ok());
  std::istringstream in(text);
  const CarmenLog log = ParseCarmenLog(in, options);
  EXPECT_EQ(log.malformed_lines, 1);
  EXPECT_EQ(log.scans.size(), 3u);
  options.max_line_chars = 10;
  EXPECT_FALSE(options.Validate().ok());
}

TEST(ParseRelations, ReadsAndCounts) {
  std::istringstream in(
      "1.5 2.5 0.3 0.1 0 0 0 0.2\n"
      "1.5 2.5 0.3\n"
      "# c\n"
      "a b c d e f g h\n");
  const RelationSet set = ParseRelations(in);
  ASSERT_EQ(set.relations.size(), 1u);
  EXPECT_EQ(set.malformed_lines, 2);
  EXPECT_DOUBLE_EQ(set.relations[0].t2_s, 2.5);
  EXPECT_DOUBLE_EQ(set.relations[0].pose.yaw_rad, 0.2);
}

TEST(ScanToPoints, DropsNoReturnsAndPlacesBeams) {
  CarmenScan scan;
  scan.ranges_m = {1.0, 81.91, 2.0, 0.01, std::nan("")};
  const std::vector<Eigen::Vector2d> p = ScanToPoints(scan, ScanGeometry{});
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NEAR(p[0].x(), 0.0, 1e-12);  // First beam at -90 deg.
  EXPECT_NEAR(p[0].y(), -1.0, 1e-12);
  EXPECT_NEAR(p[1].x(), 2.0, 1e-12);  // Middle beam straight ahead.
  EXPECT_NEAR(p[1].y(), 0.0, 1e-12);
}

TEST(ComputeRelationError, ExactPosesGiveZeroAndUnmatchedAreCounted) {
  const std::vector<double> t = {10.0, 10.1, 10.2};
  const std::vector<Pose2d> p = {{0, 0, 0}, {1, 0, 0.1}, {1, 1, kPi / 2}};
  std::vector<Relation> rel = {{10.0, 10.2, Between(p[0], p[2])},
                               {10.0004, 10.1, Between(p[0], p[1])},
                               {10.0, 11.0, Pose2d{}}};
  RelationError e = ComputeRelationError(t, p, rel);
  EXPECT_EQ(e.used, 2);
  EXPECT_EQ(e.unmatched, 1);
  EXPECT_NEAR(e.trans_mean_m, 0.0, 1e-12);
  EXPECT_NEAR(e.rot_mean_deg, 0.0, 1e-12);
  rel = {{10.0, 10.1, Pose2d{1.0, 0.3, 0.0}}};  // Off by 0.3 m and 0.1 rad.
  e = ComputeRelationError(t, p, rel);
  EXPECT_NEAR(e.trans_mean_m, 0.3, 1e-12);
  EXPECT_NEAR(e.rot_mean_deg, 0.1 * 180.0 / kPi, 1e-9);
}

TEST(EvalIcpCarmen, IcpBeatsBiasedOdometryOnSyntheticLog) {
  const Synthetic syn = MakeSynthetic(120, -1);
  const std::string clf = WriteTemp("carmen_synth.clf", syn.clf);
  const std::string rel = WriteTemp("carmen_synth.relations", syn.relations);
  std::ostringstream out;
  ASSERT_EQ(EvalIcpCarmen(clf, rel, out), 0) << out.str();
  const std::string text = out.str();
  std::printf("%s", text.c_str());
  EXPECT_NE(text.find("relations used: 142, unmatched: 0"), std::string::npos) << text;
  EXPECT_NE(text.find("0 fell back"), std::string::npos) << text;
  // Odometry: about 6 mm and 0.4 deg per step; ICP measured 0.026 deg and about 4 mm.
  EXPECT_GT(Figure(text, "odom_rot_deg"), 0.5);
  EXPECT_LT(Figure(text, "icp_rot_deg"), 0.1);
  EXPECT_LT(Figure(text, "icp_trans_m"), 0.006);
  EXPECT_LT(Figure(text, "icp_trans_m"), 0.5 * Figure(text, "odom_trans_m"));
}

// A log as the Freiburg ones are written: 180 beams at 1 deg, max-range readings, the corrected
// pose in the pose fields and the raw odometry in the odom fields.
TEST(EvalIcpCarmen, ScoresA180BeamLogWithCorrectedPoseFields) {
  const Synthetic syn = MakeSynthetic(120, -1, 180, /*corrected=*/true);
  const std::string clf = WriteTemp("carmen_180.clf", syn.clf);
  const std::string rel = WriteTemp("carmen_180.relations", syn.relations);
  for (const char* mode : {"odometry", "slam", "scan-to-scan"}) {
    EvalIcpOptions options;
    options.mode = mode;
    std::ostringstream out;
    ASSERT_EQ(EvalIcpCarmen(clf, rel, out, options), 0) << out.str();
    const std::string text = out.str();
    std::printf("%s", text.c_str());
    EXPECT_NE(text.find("log: 120 scans, 0 odom, 0 malformed lines"), std::string::npos) << text;
    EXPECT_NE(text.find("relations used: 142, unmatched: 0"), std::string::npos) << text;
    // The baseline is the raw odometry (its 0.4 deg a step drift), not the corrected fields.
    EXPECT_GT(Figure(text, "odom_rot_deg"), 0.5) << mode;
    EXPECT_TRUE(std::isfinite(Figure(text, "icp_trans_m"))) << mode;
    if (std::string(mode) != "scan-to-scan") {
      EXPECT_LT(Figure(text, "icp_rot_deg"), 0.1);
      EXPECT_LT(Figure(text, "icp_trans_m"), 0.5 * Figure(text, "odom_trans_m"));
    }
  }
}

TEST(EvalIcpCarmen, UnknownModeFails) {
  EvalIcpOptions options;
  options.mode = "slam-please";
  std::ostringstream out;
  EXPECT_EQ(EvalIcpCarmen("/nonexistent.clf", "/nonexistent.relations", out, options), 1);
  EXPECT_NE(out.str().find("unknown mode"), std::string::npos) << out.str();
}

TEST(ScanToPoints, EvenBeamCountsAreOneStepShortOfTheLeftEdge) {
  CarmenScan scan;
  scan.ranges_m.assign(180, 2.0);
  const std::vector<Eigen::Vector2d> p = ScanToPoints(scan, ScanGeometry{});
  ASSERT_EQ(p.size(), 180u);
  EXPECT_NEAR(std::atan2(p[0].y(), p[0].x()), -kPi / 2, 1e-12);
  EXPECT_NEAR(std::atan2(p[90].y(), p[90].x()), 0.0, 1e-12);
  EXPECT_NEAR(std::atan2(p[179].y(), p[179].x()), 89.0 * kPi / 180.0, 1e-12);
}

TEST(IcpOdometry, BlindScanFallsBackToOdometryOnce) {
  const Synthetic syn = MakeSynthetic(40, 20);
  std::istringstream in(syn.clf);
  const CarmenLog log = ParseCarmenLog(in);
  ASSERT_EQ(log.scans.size(), 40u);
  core::StatusOr<IcpOdometry> odo = IcpOdometry::Create(IcpOdometry::Options{});
  ASSERT_TRUE(odo.ok());
  std::vector<Pose2d> poses;
  for (const CarmenScan& scan : log.scans) {
    const IcpOdometry::Step step = odo->Add(scan);
    EXPECT_EQ(step.icp_valid, &scan != &log.scans[20]);
    poses.push_back(step.pose);
  }
  EXPECT_EQ(odo->fallbacks(), 1);
  // The blind step carries the odometry increment.
  const Pose2d inc = Between(poses[19], poses[20]);
  const Pose2d odo_inc = Between(log.scans[19].odom_pose, log.scans[20].odom_pose);
  EXPECT_NEAR(inc.x_m, odo_inc.x_m, 1e-9);
  EXPECT_NEAR(inc.yaw_rad, odo_inc.yaw_rad, 1e-9);
  // Scan 21 is matched across the gap to scan 19, so the estimate stays close to the truth.
  const Pose2d end_err =
      Between(Between(syn.truth[0], syn.truth[39]), Between(poses[0], poses[39]));
  EXPECT_LT(std::hypot(end_err.x_m, end_err.y_m), 0.1);
  EXPECT_LT(std::abs(end_err.yaw_rad), 0.02);
  const Pose2d odo_err = Between(Between(syn.truth[0], syn.truth[39]),
                                 Between(log.scans[0].odom_pose, log.scans[39].odom_pose));
  EXPECT_GT(std::abs(odo_err.yaw_rad), 0.2);
}

TEST(IcpOdometry, RejectsBadOptions) {
  IcpOdometry::Options o;
  o.geometry.min_range_m = 60.0;
  EXPECT_FALSE(IcpOdometry::Create(o).ok());
  o = {};
  o.key_angle_rad = -1.0;
  EXPECT_FALSE(IcpOdometry::Create(o).ok());
}

TEST(EvalIcpCarmen, MissingFilesFail) {
  std::ostringstream out;
  EXPECT_EQ(EvalIcpCarmen("/nonexistent.clf", "/nonexistent.relations", out), 1);
  EXPECT_NE(out.str().find("cannot open"), std::string::npos);
}

// The MIT CSAIL log (Kümmerle et al. 2009), first 300 scans, when ../shared/data is present.
TEST(EvalIcpCarmen, MitCsailFirst300Scans) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/../shared/data/carmen/mit-csail/";
  if (!std::filesystem::exists(dir + "mit-csail.clf")) {
    GTEST_SKIP() << "no " << dir << "mit-csail.clf (shared data not present)";
  }
  std::ostringstream out;
  EvalIcpOptions options;
  options.max_scans = 300;
  ASSERT_EQ(EvalIcpCarmen(dir + "mit-csail.clf", dir + "mit-csail.relations", out, options), 0)
      << out.str();
  std::printf("%s", out.str().c_str());
  EXPECT_LT(Figure(out.str(), "icp_rot_deg"), Figure(out.str(), "odom_rot_deg"));
  EXPECT_LT(Figure(out.str(), "icp_trans_m"), 0.1);
}

// The whole MIT CSAIL log through lidar SLAM, when ../shared/data is present: at or below
// Cartographer's 0.035 m a relation, the bar (measured 0.0322 m, 0.45 deg).
TEST(EvalIcpCarmen, MitCsailSlamReachesCartographersFigure) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/../shared/data/carmen/mit-csail/";
  if (!std::filesystem::exists(dir + "mit-csail.clf")) {
    GTEST_SKIP() << "no " << dir << "mit-csail.clf (shared data not present)";
  }
  EvalIcpOptions options;
  options.mode = "slam";
  std::ostringstream out;
  ASSERT_EQ(EvalIcpCarmen(dir + "mit-csail.clf", dir + "mit-csail.relations", out, options), 0)
      << out.str();
  std::printf("%s", out.str().c_str());
  EXPECT_NE(out.str().find("relations used: 1172, unmatched: 0"), std::string::npos);
  EXPECT_LE(Figure(out.str(), "icp_trans_m"), 0.035);
  EXPECT_LE(Figure(out.str(), "icp_rot_deg"), 1.4);
}

}  // namespace
}  // namespace autopilot::estimation
