// The state estimator in the whole task graph: `autopilot sim` drives a 3.2 m circle on the campus
// for ~3 minutes, and the log's POSE_ESTIMATE is scored against SIM_TRUTH (ATE, RPE) with the raw
// GNSS fixes as the baseline. The simulated receiver: 2.5 m CEP at open sky, a wandering bias
// (Gauss-Markov, 120 s) plus white noise, multipath steps; the IMU: MPU9250 noise and a gyro
// bias of up to 1 deg/s; the lidar: the X4 over the simulated world.
// Thresholds are stated in each test; figures are printed for the README.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/estimation/trajectory_metrics.hpp"
#include "autopilot/sim/site.hpp"
#include "autopilot/sim/world.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "subprocess.hpp"

namespace autopilot {
namespace {

using estimation::CompareFixes;
using estimation::CompareTrajectories;
using estimation::ErrorStats;
using estimation::LoggedTrajectories;
using estimation::PoseSample;
using estimation::TrajectoryMetrics;
using estimation::TrajectoryMetricsOptions;
using testing::RunProgram;

const std::string kBin = AUTOPILOT_BIN;
const std::string kSimConfig = std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml";
constexpr double kRunS = 180.0;
// A guard against a hung run, not a time limit (under ctest's 600 s). A run takes ~0.2x its
// simulated time here; with ENet on 2 OpenMP threads it took 1-1.3x beside another system test,
// and a loaded CI machine passed the 240 s this was.
constexpr double kHangGuardS = 540.0;

std::string Temp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// sim.toml (overlaying config/robot.toml by its absolute path) with the circle script and
// `edits` (exact "key = value" replacements) applied.
std::string CircleConfig(const std::string& name,
                         const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string config = ReadText(kSimConfig);
  const auto set = [&](const std::string& from, const std::string& to) {
    const auto at = config.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) config.replace(at, from.size(), to);
  };
  set("overlay_of = \"robot.toml\"",
      "overlay_of = \"" + std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml\"");
  // Still 4 s, 8 m east, then a right-hand circle of 3.2 m radius (steering -0.08 rad) at 0.8
  // m/s: clear of the buildings around the start for the whole run.
  const auto script_at = config.find("script = [");
  const auto script_end = config.find(']', script_at);
  config.replace(script_at, script_end + 1 - script_at,
                 "script = [\"4 0 0\", \"10 0.8 0\", \"170 0.8 -0.08\"]");
  for (const auto& [from, to] : edits) set(from, to);
  const std::string path = Temp(name + ".toml");
  std::ofstream(path) << config;
  return path;
}

struct SimRun {
  LoggedTrajectories log;
  std::vector<autopilot::pose_estimate_t> poses;
};

SimRun SimCircle(const std::string& name,
                 const std::vector<std::pair<std::string, std::string>>& edits = {},
                 int seed = 1) {
  SimRun run;
  const std::string config = CircleConfig(name, edits);
  const std::string log_path = Temp(name + ".lcm");
  const auto r = RunProgram({kBin, "sim", "--config", config, "--duration", std::to_string(kRunS),
                             "--speed", "0", "--seed", std::to_string(seed), "--log", log_path,
                             "--lcm-url", ""},
                            kHangGuardS);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  auto logged = estimation::ReadLoggedTrajectories(log_path);
  EXPECT_TRUE(logged.ok()) << logged.status().ToString();
  if (logged.ok()) run.log = std::move(logged).value();
  lcm::LogFile f(log_path, "r");
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel != "POSE_ESTIMATE") continue;
    autopilot::pose_estimate_t m;
    if (m.decode(e->data, 0, e->datalen) > 0) run.poses.push_back(std::move(m));
  }
  return run;
}

TrajectoryMetricsOptions Window(double from_s, double to_s) {
  TrajectoryMetricsOptions o;
  o.from_s = from_s;
  o.to_s = to_s;
  return o;
}

void Print(const char* what, const TrajectoryMetrics& m, const ErrorStats& gnss) {
  std::printf(
      "[ figures  ] %s: ATE rmse %.3f m (p95 %.3f, max %.3f), heading rmse %.2f deg, RPE(1 s) "
      "%.3f m / %.2f deg; raw GNSS rmse %.3f m (p95 %.3f); %lld of %lld not converged\n",
      what, m.ate_m.rmse, m.ate_m.p95, m.ate_m.max, m.ate_yaw_rad.rmse * 180.0 / M_PI,
      m.rpe_trans_m.rmse, m.rpe_yaw_rad.rmse * 180.0 / M_PI, gnss.rmse, gnss.p95,
      static_cast<long long>(m.invalid_estimates), static_cast<long long>(m.truth_samples));
}

// Two runs of the circle scored over the same window, printed under their names.
struct Paired {
  TrajectoryMetrics a, b;
};
Paired ScorePair(const SimRun& a, const char* a_name, const SimRun& b, const char* b_name);

const autopilot::estimator_source_t* Source(const autopilot::pose_estimate_t& p,
                                            const std::string& name) {
  for (const auto& s : p.sources) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

// The largest step of the estimate between consecutive outputs (a smooth estimate has none).
double LargestStepM(const std::vector<PoseSample>& track, double from_s, double to_s) {
  double largest = 0.0;
  for (std::size_t i = 1; i < track.size(); ++i) {
    const double t = core::ToSeconds(track[i].t_us);
    if (t < from_s || t > to_s) continue;
    largest = std::max(
        largest, std::hypot(track[i].x_m - track[i - 1].x_m, track[i].y_m - track[i - 1].y_m));
  }
  return largest;
}

double PositionStdAt(const SimRun& run, double t_s) {
  double out = std::nan("");
  for (const auto& p : run.poses) {
    if (core::ToSeconds(p.header.sample_time_us) > t_s) break;
    out = p.position_std_m;
  }
  return out;
}

// Scored from 30 s: the first seconds are the warm start, arming and the first metres.
constexpr double kFromS = 30.0;

Paired ScorePair(const SimRun& a, const char* a_name, const SimRun& b, const char* b_name) {
  const auto w = Window(kFromS, kRunS);
  Paired out{CompareTrajectories(a.log.estimate, a.log.truth, w),
             CompareTrajectories(b.log.estimate, b.log.truth, w)};
  const ErrorStats gnss = CompareFixes(b.log.fixes, b.log.truth, w);
  Print(a_name, out.a, gnss);
  Print(b_name, out.b, gnss);
  return out;
}

TEST(EstimationSimTest, EkfBeatsRawGnssWithTheDefaultReceiver) {
  // The default receiver's error is mostly a bias that wanders over minutes: fusion cannot
  // remove what stays constant over the run, only the noise and the multipath steps. Thresholds:
  // ATE below 0.95x the raw GNSS RMSE and its p95 below the raw p95; heading within 2 deg RMS; the
  // 1 s motion within 0.3 m; converged at 99 % of the scored samples.
  const SimRun run = SimCircle("ekf_default");
  const auto w = Window(kFromS, kRunS);
  const TrajectoryMetrics m = CompareTrajectories(run.log.estimate, run.log.truth, w);
  const ErrorStats gnss = CompareFixes(run.log.fixes, run.log.truth, w);
  Print("default receiver", m, gnss);
  ASSERT_GT(m.ate_m.count, 1000);
  EXPECT_LT(m.invalid_estimates, m.truth_samples / 100);
  EXPECT_LT(m.ate_m.rmse, 0.95 * gnss.rmse);
  EXPECT_LT(m.ate_m.p95, gnss.p95);
  EXPECT_LT(m.ate_yaw_rad.rmse, 2.0 * M_PI / 180.0);
  EXPECT_LT(m.rpe_trans_m.rmse, 0.3);
}

TEST(EstimationSimTest, EkfHalvesTheErrorOfAFastDecorrelatingReceiver) {
  // The same 2.5 m CEP with a bias that decorrelates in 10 s (a phone-grade receiver): the EKF
  // averages it over many fixes. Threshold: ATE below 0.7x the raw GNSS RMSE.
  const SimRun run = SimCircle(
      "ekf_fast_bias", {{"gnss_bias_time_constant_s = 120.0", "gnss_bias_time_constant_s = 10.0"}});
  const auto w = Window(kFromS, kRunS);
  const TrajectoryMetrics m = CompareTrajectories(run.log.estimate, run.log.truth, w);
  const ErrorStats gnss = CompareFixes(run.log.fixes, run.log.truth, w);
  Print("10 s bias", m, gnss);
  ASSERT_GT(m.ate_m.count, 1000);
  EXPECT_LT(m.ate_m.rmse, 0.7 * gnss.rmse);
}

TEST(EstimationSimTest, SixtySecondGnssOutageGrowsSmoothlyAndRecovers) {
  // No GNSS from 60 to 120 s: IMU and lidar odometry carry the estimate. Thresholds: it stays
  // converged (98 % of the samples); no step between consecutive outputs over 0.6 m during the
  // outage (smooth but for the map's corrections: a wall or road-edge match taken after the std
  // has grown moves the estimate by up to ~0.5 m); its error grows by less than 3 m over the
  // outage; its position std grows during the outage and shrinks again once GNSS is back (below its
  // end-of-outage value 30 s later: the first fixes back are a jump the gate holds off, then takes
  // with inflated noise); after it, the error is the receiver's again (within 1.1x the raw GNSS
  // RMSE). The supervisor holds the robot (WAIT) while the position std exceeds 1 m, from the end
  // of the outage on.
  const SimRun run =
      SimCircle("ekf_outage", {{"gnss_silent_from_s = -1.0", "gnss_silent_from_s = 60.0"},
                               {"gnss_silent_for_s = 0.0", "gnss_silent_for_s = 60.0"}});
  const TrajectoryMetrics before =
      CompareTrajectories(run.log.estimate, run.log.truth, Window(50.0, 60.0));
  const TrajectoryMetrics during =
      CompareTrajectories(run.log.estimate, run.log.truth, Window(60.0, 120.0));
  const TrajectoryMetrics after =
      CompareTrajectories(run.log.estimate, run.log.truth, Window(130.0, kRunS));
  const ErrorStats gnss_after = CompareFixes(run.log.fixes, run.log.truth, Window(130.0, kRunS));
  Print("outage: before", before, CompareFixes(run.log.fixes, run.log.truth, Window(50.0, 60.0)));
  Print("outage: during", during, ErrorStats{});
  Print("outage: after", after, gnss_after);
  ASSERT_GT(during.ate_m.count, 500);
  EXPECT_LT(during.invalid_estimates, during.truth_samples / 50);
  EXPECT_LT(during.ate_m.max - before.ate_m.mean, 3.0);
  const double step_during = LargestStepM(run.log.estimate, 60.0, 120.0);
  const double step_back = LargestStepM(run.log.estimate, 120.0, 150.0);
  const double std_before = PositionStdAt(run, 59.0);
  const double std_end = PositionStdAt(run, 120.0);
  const double std_back = PositionStdAt(run, 150.0);
  std::printf(
      "[ figures  ] outage: largest output step %.3f m during, %.3f m when GNSS returns; position "
      "std %.2f m at 59 s, %.2f m at 120 s, %.2f m at 150 s\n",
      step_during, step_back, std_before, std_end, std_back);
  EXPECT_LT(step_during, 0.6);
  EXPECT_GT(std_end, 1.5 * std_before);
  EXPECT_LT(std_back, std_end);
  EXPECT_LT(after.ate_m.rmse, 1.1 * gnss_after.rmse);
}

TEST(EstimationSimTest, LidarOdometryTenSecondsLateIsFusedAtItsTime) {
  // Every lidar odometry result reaches the EKF 10 s after its scan (a lagging source, inside
  // the 12 s horizon). Thresholds: converged at 99 % of the samples, ATE below the raw GNSS RMSE,
  // the source reported lagging by 9-11 s with its samples fused out of order, none dropped.
  const SimRun run = SimCircle("ekf_lidar_late",
                               {{"lidar_odometry_delay_s = 0.0", "lidar_odometry_delay_s = 10.0"}});
  const auto w = Window(kFromS, kRunS);
  const TrajectoryMetrics m = CompareTrajectories(run.log.estimate, run.log.truth, w);
  const ErrorStats gnss = CompareFixes(run.log.fixes, run.log.truth, w);
  Print("lidar 10 s late", m, gnss);
  ASSERT_GT(m.ate_m.count, 1000);
  EXPECT_LT(m.invalid_estimates, m.truth_samples / 100);
  EXPECT_LT(m.ate_m.rmse, gnss.rmse);
  ASSERT_FALSE(run.poses.empty());
  const auto* lidar = Source(run.poses.back(), "relative_pose");
  ASSERT_NE(lidar, nullptr);
  EXPECT_GT(lidar->delay_s, 9.0);
  EXPECT_LT(lidar->delay_s, 11.0);
  EXPECT_GT(lidar->accepted, 500);  // one per keyscan step, ~4 per second
  EXPECT_GT(lidar->out_of_order, 500);
  EXPECT_EQ(lidar->too_old, 0);
  // Fused late it is still in use: at most poses of the run (not where the lidar sees too little
  // for a match it is sure of, on part of each lap).
  std::size_t in_use = 0, poses = 0;
  for (const auto& p : run.poses) {
    if (const auto* s = Source(p, "relative_pose");
        s != nullptr && p.header.publish_time_us >= 30'000'000) {
      ++poses;
      if (s->in_use) ++in_use;
    }
  }
  std::printf("[ figures  ] lidar odometry in use at %zu of %zu poses\n", in_use, poses);
  EXPECT_GT(in_use, poses / 2);
  EXPECT_NE(lidar->note.find("lagging"), std::string::npos) << lidar->note;
}

TEST(EstimationSimTest, GnssTenSecondsLateIsFusedAtItsMeasurementTime) {
  // The receiver delivers every epoch 10 s late (with its measurement's UTC): the fixes are
  // stamped with their measurement time and fused by re-propagation. Thresholds: converged at
  // 99 % of the samples after 30 s, ATE below the raw GNSS RMSE, the source reported lagging.
  const SimRun run = SimCircle("ekf_gnss_late", {{"gnss_delay_s = 0.0", "gnss_delay_s = 10.0"}});
  const auto w = Window(kFromS, kRunS);
  const TrajectoryMetrics m = CompareTrajectories(run.log.estimate, run.log.truth, w);
  const ErrorStats gnss = CompareFixes(run.log.fixes, run.log.truth, w);
  Print("GNSS 10 s late", m, gnss);
  ASSERT_GT(m.ate_m.count, 1000);
  EXPECT_LT(m.invalid_estimates, m.truth_samples / 100);
  EXPECT_LT(m.ate_m.rmse, gnss.rmse);
  ASSERT_FALSE(run.poses.empty());
  const auto* g = Source(run.poses.back(), "gnss_position");
  ASSERT_NE(g, nullptr);
  EXPECT_GT(g->delay_s, 9.0);
  EXPECT_GT(g->accepted, 500);
}

TEST(EstimationSimTest, VisualOdometryOnRenderedFramesIsFusedAndMatchesTheTruth) {
  // The simulated Astra's colour and depth at 320x240 and 10 Hz, RGB-D visual odometry on them,
  // fused by the EKF as relative motion. Thresholds: at least 80 % of the frames pass the
  // quality gate, their increments are within 1 cm (median) and 3 cm (p95) of the truth's, the
  // EKF takes them (in use, under 2 % gated), and the estimate stays below the raw GNSS error.
  // Road edges off: the figures are visual odometry's alone.
  const SimRun run = SimCircle("ekf_vo", {{"depth = false", "depth = true\nvisual_odometry = true"},
                                          {"road_edges = true", "road_edges = false"},
                                          {"depth_rate_hz = 1.0", "depth_rate_hz = 10.0"}});
  std::map<std::int64_t, autopilot::sim_truth_t> truth;
  std::vector<double> err_m;
  int frames = 0, valid = 0;
  lcm::LogFile f(Temp("ekf_vo.lcm"), "r");
  std::vector<autopilot::lidar_odometry_t> vo;
  double bias_x = 0.0, bias_y = 0.0, bias_yaw = 0.0, truth_x = 0.0;  // Sums over the frames.
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel == "SIM_TRUTH") {
      autopilot::sim_truth_t t;
      t.decode(e->data, 0, e->datalen);
      truth[e->timestamp] = t;
    } else if (e->channel == "VISUAL_ODOMETRY") {
      autopilot::lidar_odometry_t m;
      m.decode(e->data, 0, e->datalen);
      vo.push_back(m);
    }
  }
  for (const auto& m : vo) {
    ++frames;
    if (!m.header.valid) continue;
    ++valid;
    const auto a = truth.find(m.from_time_us), b = truth.find(m.header.sample_time_us);
    if (a == truth.end() || b == truth.end()) continue;
    const double c = std::cos(a->second.yaw_rad), sn = std::sin(a->second.yaw_rad);
    const double dx = b->second.x_m - a->second.x_m, dy = b->second.y_m - a->second.y_m;
    const double tx = c * dx + sn * dy, ty = -sn * dx + c * dy;
    err_m.push_back(std::hypot(m.dx_m - tx, m.dy_m - ty));
    bias_x += m.dx_m - tx;
    bias_y += m.dy_m - ty;
    bias_yaw += std::remainder(m.dyaw_rad - (b->second.yaw_rad - a->second.yaw_rad), 2.0 * M_PI);
    truth_x += tx;
  }
  ASSERT_GT(err_m.size(), 100u);
  std::sort(err_m.begin(), err_m.end());
  const double median = err_m[err_m.size() / 2];
  const double p95 = err_m[err_m.size() * 95 / 100];
  const auto w = Window(kFromS, kRunS);
  const TrajectoryMetrics m = CompareTrajectories(run.log.estimate, run.log.truth, w);
  const ErrorStats gnss = CompareFixes(run.log.fixes, run.log.truth, w);
  Print("visual odometry on", m, gnss);
  std::printf(
      "[ figures  ] visual odometry: %d of %d frames valid, increment error median %.4f m, "
      "p95 %.4f m; summed over them: forward %+.3f m of %.1f m, sideways %+.3f m, yaw %+.4f rad\n",
      valid, frames, median, p95, bias_x, truth_x, bias_y, bias_yaw);
  EXPECT_GT(valid, frames * 8 / 10);
  EXPECT_LT(median, 0.01);
  EXPECT_LT(p95, 0.03);
  ASSERT_FALSE(run.poses.empty());
  const auto* s = Source(run.poses.back(), "visual_odometry");
  ASSERT_NE(s, nullptr);
  EXPECT_TRUE(s->in_use);
  EXPECT_GT(s->accepted, valid * 9 / 10);
  EXPECT_LT(s->gated, valid / 50 + 1);
  EXPECT_LT(m.ate_m.rmse, gnss.rmse);
}

// Every odometry source helps or stays out: the same circle, camera at 10 Hz, with and without
// visual odometry fused. (The circle's 0.91 m with VO once quoted against 0.040 m without came
// from two different runs: the VO test also turns the road edges off, and without them the
// circle's ATE is that with or without VO.) Threshold: no worse than 10 % + 1 cm.
TEST(EstimationSimTest, VisualOdometryOnDoesNotWorsenTheCircle) {
  const std::vector<std::pair<std::string, std::string>> camera = {
      {"depth = false", "depth = true"}, {"depth_rate_hz = 1.0", "depth_rate_hz = 10.0"}};
  auto with_vo = camera;
  with_vo[0].second = "depth = true\nvisual_odometry = true";
  const SimRun off = SimCircle("ekf_vo_off", camera);
  const SimRun on = SimCircle("ekf_vo_on", with_vo);
  const Paired m =
      ScorePair(off, "camera on, visual odometry off", on, "camera on, visual odometry on");
  ASSERT_FALSE(on.poses.empty());
  const auto* s = Source(on.poses.back(), "visual_odometry");
  ASSERT_NE(s, nullptr);
  EXPECT_TRUE(s->in_use);
  EXPECT_LE(m.b.ate_m.rmse, 1.1 * m.a.ate_m.rmse + 0.01);
}

// A map folder written by `map build` against the bundled campus's buildings (the world of
// `seed`): its occupied cells, and the distances to the nearest building wall of those within
// 1 m of one, sorted.
struct MapWalls {
  int occupied = 0;
  std::vector<double> near;
  double median() const { return near.empty() ? std::nan("") : near[near.size() / 2]; }
  double p90() const { return near.empty() ? std::nan("") : near[near.size() * 9 / 10]; }
};

MapWalls WallsAgainstBuildings(const std::string& map_dir, std::uint64_t seed) {
  MapWalls out;
  // The map back from its files: resolution and origin from the YAML, cells from the PGM.
  const std::string yaml = ReadText(map_dir + "/map.yaml");
  double res = 0.0, ox = 0.0, oy = 0.0;
  EXPECT_EQ(std::sscanf(yaml.c_str() + yaml.find("resolution:"), "resolution: %lf", &res), 1);
  EXPECT_EQ(std::sscanf(yaml.c_str() + yaml.find("origin:"), "origin: [%lf, %lf", &ox, &oy), 2);
  const cv::Mat image = cv::imread(map_dir + "/map.pgm", cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(image.empty());
  auto site = sim::LoadSite(std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml");
  EXPECT_TRUE(site.ok()) << site.status().ToString();
  if (!site.ok() || image.empty()) return out;
  auto world = sim::World::FromOsmFile(site->map_path, sim::WorldOptionsFromSite(*site, seed));
  EXPECT_TRUE(world.ok()) << world.status().ToString();
  if (!world.ok()) return out;
  auto to_building = [&](double x, double y) {
    double best = std::numeric_limits<double>::infinity();
    for (const sim::Solid& solid : world->solids()) {
      if (solid.kind != sim::HitKind::kBuilding) continue;
      for (size_t i = 0; i < solid.ring.size(); ++i) {
        const sim::Point2& a = solid.ring[i];
        const sim::Point2& b = solid.ring[(i + 1) % solid.ring.size()];
        const double ex = b.x_m - a.x_m, ey = b.y_m - a.y_m;
        const double l2 = ex * ex + ey * ey;
        const double u =
            l2 > 0 ? std::clamp(((x - a.x_m) * ex + (y - a.y_m) * ey) / l2, 0.0, 1.0) : 0.0;
        best = std::min(best, std::hypot(a.x_m + u * ex - x, a.y_m + u * ey - y));
      }
    }
    return best;
  };
  for (int row = 0; row < image.rows; ++row) {
    for (int col = 0; col < image.cols; ++col) {
      if (image.at<std::uint8_t>(row, col) != 0) continue;
      ++out.occupied;
      const double x = ox + (col + 0.5) * res, y = oy + (image.rows - row - 0.5) * res;
      const double d = to_building(x, y);
      if (d < 1.0) out.near.push_back(d);
    }
  }
  std::sort(out.near.begin(), out.near.end());
  return out;
}

// `map build --log` on a logged delivery of the bundled campus (seed 5, mission 3): the grid's
// occupied cells near a building (within 1 m of one) lie a median under 0.1 m from its walls.
TEST(EstimationSimTest, MapBuildFromADeliveryLogPutsTheWallsOnTheBuildings) {
  const std::string log_path = Temp("map_drive.lcm");
  const auto sim = RunProgram({kBin, "sim", "--campaign", "6", "--campaign-only", "3", "--seed",
                               "5", "--speed", "0", "--log", log_path, "--lcm-url", ""},
                              kHangGuardS);
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const std::string out = Temp("map_drive");
  const auto r = RunProgram({kBin, "map", "build", "--log", log_path + ".3", "--out", out}, 120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  std::printf("%s", r.out.c_str());
  const MapWalls walls = WallsAgainstBuildings(out, 5);
  ASSERT_GT(walls.near.size(), std::size_t{200});
  std::printf("[ figures  ] map build: %d occupied cells, %zu within 1 m of a building: median "
              "%.3f m, p90 %.3f m from its walls\n",
              walls.occupied, walls.near.size(), walls.median(), walls.p90());
  EXPECT_LT(walls.median(), 0.1);
}

// A site mapped by driving it once, then localised against what the lidar saw: a 10-minute
// logged drive (the circle for 600 s, a lap every ~25 s) through `map build --log` closes its
// loops and puts the walls a median under 0.1 m from the buildings; a second drive on another
// seed (other GNSS errors, other walkers) matched against that map alone
// (estimation.map_source = "lidar-map") reaches the ATE it reaches against the outlines:
// within 10 % + 1 cm, the map matcher accepted as often within 10 %.
TEST(EstimationSimTest, ALidarMapOfATenMinuteDriveLocalisesTheNextDrive) {
  const std::string config = CircleConfig(
      "lidar_map_drive", {{"script = [\"4 0 0\", \"10 0.8 0\", \"170 0.8 -0.08\"]",
                           "script = [\"4 0 0\", \"10 0.8 0\", \"590 0.8 -0.08\"]"}});
  const std::string log_path = Temp("lidar_map_drive.lcm");
  const auto drive = RunProgram({kBin, "sim", "--config", config, "--duration", "600", "--speed",
                                 "0", "--log", log_path, "--lcm-url", ""},
                                kHangGuardS);
  ASSERT_EQ(drive.exit_code, 0) << drive.err;
  const std::string map_dir = Temp("lidar_map");
  const auto built = RunProgram({kBin, "map", "build", "--log", log_path, "--out", map_dir}, 300.0);
  ASSERT_EQ(built.exit_code, 0) << built.err << built.out;
  std::printf("%s", built.out.c_str());
  int closures = -1;
  const auto at = built.out.find(" keyframes, ");
  ASSERT_NE(at, std::string::npos) << built.out;
  ASSERT_EQ(std::sscanf(built.out.c_str() + at, " keyframes, %d loop closures", &closures), 1);
  EXPECT_GT(closures, 20);
  const MapWalls walls = WallsAgainstBuildings(map_dir, 1);
  ASSERT_GT(walls.near.size(), std::size_t{200});
  EXPECT_LT(walls.median(), 0.1);

  const SimRun outlines = SimCircle("lidar_map_outlines", {}, 2);
  const SimRun lidar = SimCircle(
      "lidar_map_localised",
      {{"[estimation]", "[estimation]\nmap_source = \"lidar-map\"\nlidar_map = \"" + map_dir +
                            "/map.yaml\""}},
      2);
  const Paired m =
      ScorePair(outlines, "seed 2 against the outlines", lidar, "seed 2 against the lidar map");
  ASSERT_FALSE(outlines.poses.empty());
  ASSERT_FALSE(lidar.poses.empty());
  const auto* s_out = Source(outlines.poses.back(), "map_match");
  const auto* s_lid = Source(lidar.poses.back(), "map_match");
  ASSERT_NE(s_out, nullptr);
  ASSERT_NE(s_lid, nullptr);
  std::printf("[ figures  ] lidar map: %d closures, %d occupied cells, walls median %.3f m, p90 "
              "%.3f m from the buildings; map matches accepted: %lld outlines, %lld lidar map\n",
              closures, walls.occupied, walls.median(), walls.p90(),
              static_cast<long long>(s_out->accepted), static_cast<long long>(s_lid->accepted));
  EXPECT_GT(s_lid->accepted, 9 * s_out->accepted / 10);
  EXPECT_LE(m.b.ate_m.rmse, 1.1 * m.a.ate_m.rmse + 0.01);
}

}  // namespace
}  // namespace autopilot
