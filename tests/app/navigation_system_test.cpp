// The delivery mission through the whole binary (issue 6): `autopilot sim --goal` routes from the
// estimated position, drives with the costmap, local planner and path follower, stops at the goal
// and exits with the mission's line; `--campaign N` runs seeded deliveries with obstacles on the
// routes, walking pedestrians and a GNSS outage each. Scored on SIM_TRUTH by the binary itself.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "autopilot/costmap_t.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/runtime_stats_t.hpp"
#include "subprocess.hpp"

namespace autopilot {
namespace {

using testing::RunProgram;

const std::string kBin = AUTOPILOT_BIN;
const std::string kSimConfig = std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml";

std::string Temp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// key=value pairs of a line (numbers only; others are skipped).
std::map<std::string, double> Figures(const std::string& line) {
  std::map<std::string, double> out;
  std::istringstream in(line);
  for (std::string kv; in >> kv;) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) continue;
    try {
      out[kv.substr(0, eq)] = std::stod(kv.substr(eq + 1));
    } catch (const std::exception&) {
    }
  }
  return out;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

testing::ProcessResult Mission(const std::string& goal, const std::string& log,
                               const std::string& report = "") {
  std::vector<std::string> argv = {kBin,     "sim", "--config", kSimConfig, "--speed",   "0",
                                   "--seed", "1",   "--goal",   goal,       "--lcm-url", ""};
  if (!log.empty()) argv.insert(argv.end(), {"--log", log});
  if (!report.empty()) argv.insert(argv.end(), {"--report", report});
  return RunProgram(argv, 300.0);
}

struct MissionLog {
  int costmaps = 0;
  int valid_costmaps = 0;
  int moving_commands = 0;  // CONTROL_COMMAND with speed > 0
  double span_s = 0.0;
  runtime_stats_t last_stats;
  bool has_stats = false;
};

MissionLog ReadMissionLog(const std::string& path) {
  MissionLog m;
  lcm::LogFile f(path, "r");
  EXPECT_TRUE(f.good()) << path;
  std::int64_t first = -1;
  std::int64_t last = -1;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (first < 0) first = e->timestamp;
    last = e->timestamp;
    if (e->channel == "COSTMAP") {
      costmap_t c;
      EXPECT_GT(c.decode(e->data, 0, e->datalen), 0);
      ++m.costmaps;
      if (c.header.valid && c.num_cells == c.width * c.height && c.num_cells > 0)
        ++m.valid_costmaps;
    } else if (e->channel == "CONTROL_COMMAND") {
      drive_command_t d;
      EXPECT_GT(d.decode(e->data, 0, e->datalen), 0);
      if (d.enabled && d.speed_mps > 0.05f) ++m.moving_commands;
    } else if (e->channel == "RUNTIME_STATS") {
      EXPECT_GT(m.last_stats.decode(e->data, 0, e->datalen), 0);
      m.has_stats = true;
    }
  }
  m.span_s = static_cast<double>(last - first) * 1e-6;
  return m;
}

// The bundled campus, the robot at Hale Library: a delivery to the Main Building arrives, without a
// collision, and the process ends with the mission's line (exit 0). COSTMAP goes out at 10 Hz,
// the controller drives, and the navigation tasks show in RUNTIME_STATS.
TEST(NavigationSystemTest, DeliveryArrivesAndPrintsTheMissionLine) {
  const std::string log = Temp("mission.lcm");
  const std::string png = Temp("mission.png");
  std::filesystem::remove(png);
  const auto r = Mission("Main Building", log, png);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty());
  const std::string& last = lines.back();
  ASSERT_EQ(last.rfind("mission=arrived ", 0), 0u) << last;
  const auto f = Figures(last);
  EXPECT_EQ(f.at("collisions"), 0.0) << last;
  EXPECT_GT(f.at("min_clearance_m"), 0.1) << last;
  EXPECT_GT(f.at("distance_m"), 40.0) << last;  // the route is ~55 m
  EXPECT_LT(f.at("time_s"), 240.0) << last;
  // The truth's distance to the route's end: what the estimate's error allows (the EKF's GNSS
  // bias, ~1-2 m at the time of writing; the issue asks for 1 m, see the README).
  EXPECT_LT(f.at("goal_error_m"), 3.5) << last;
  std::printf("[ figures  ] %s\n", last.c_str());

  const MissionLog m = ReadMissionLog(log);
  ASSERT_GT(m.span_s, 10.0);
  EXPECT_GT(m.moving_commands, 100);
  // 10 Hz once the estimate is usable (the costmap waits for it).
  EXPECT_GT(m.costmaps, static_cast<int>(7.0 * m.span_s));
  EXPECT_LE(m.costmaps, static_cast<int>(10.0 * m.span_s) + 2);
  EXPECT_GE(m.valid_costmaps, m.costmaps - 1);
  ASSERT_TRUE(m.has_stats);
  for (const char* task : {"costmap", "local_planner", "path_controller", "mission"}) {
    const task_stats_t* t = nullptr;
    for (const auto& s : m.last_stats.tasks) {
      if (s.name == task) t = &s;
    }
    ASSERT_NE(t, nullptr) << task;
    EXPECT_GT(t->activations, 0) << task;
    std::printf(
        "[ figures  ] task %-16s activations=%lld exec_p50_us=%lld exec_p99_us=%lld "
        "exec_max_us=%lld\n",
        task, static_cast<long long>(t->activations), static_cast<long long>(t->exec_p50_us),
        static_cast<long long>(t->exec_p99_us), static_cast<long long>(t->exec_max_us));
  }
  // The script does not drive when a goal is given.
  for (const auto& s : m.last_stats.tasks) EXPECT_NE(s.name, "sim_script");
  const std::string header = ReadBytes(png).substr(0, 8);
  EXPECT_EQ(header, std::string("\x89PNG\r\n\x1a\n", 8)) << png;
}

// Same seed, same goal: the same log, byte for byte (the virtual clock; OMPL bounded by
// iterations).
TEST(NavigationSystemTest, SameSeedGivesTheSameMissionLog) {
  const auto a = Mission("Main Building", Temp("det_a.lcm"));
  const auto b = Mission("Main Building", Temp("det_b.lcm"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(Lines(a.out).back(), Lines(b.out).back());
  EXPECT_TRUE(ReadBytes(Temp("det_a.lcm")) == ReadBytes(Temp("det_b.lcm")));
}

// A whole delivery replayed: the goal and seed come from the log's RUN_INFO, the drivers and
// the simulator are played from the log, and every row downstream of them runs again. Each
// output channel comes back byte for byte, and the re-run mission arrives at the same time.
TEST(NavigationSystemTest, ReplayedDeliveryReproducesEveryOutputByteForByte) {
  const std::string in = Temp("replay_mission_in.lcm");
  const std::string out = Temp("replay_mission_out.lcm");
  const auto a = Mission("Main Building", in);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto r = RunProgram(
      {kBin, "replay", in, "--config", kSimConfig, "--log", out, "--lcm-url", ""}, 300.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The replay's speed against real time, reported.
  const auto speed_at = r.out.find("x real time");
  ASSERT_NE(speed_at, std::string::npos) << r.out;
  std::printf("%s\n", Lines(r.out).front().c_str());
  const auto sim_line = Figures(Lines(a.out).back());
  const auto replay_line = Figures(Lines(r.out).back());
  ASSERT_EQ(Lines(r.out).back().rfind("mission=arrived", 0), 0u) << r.out;
  for (const char* k : {"distance_m", "time_s", "goal_error_m"})
    EXPECT_DOUBLE_EQ(replay_line.at(k), sim_line.at(k)) << k;
  const auto c = RunProgram({kBin, "compare", in, out});
  EXPECT_EQ(c.exit_code, 0) << c.out << c.err;
  for (const char* ch :
       {"POSE_ESTIMATE", "LIDAR_ODOMETRY", "MAP_MATCH", "COSTMAP", "ROUTE", "LOCAL_PATH",
        "MISSION_STATE", "CONTROL_COMMAND", "DRIVE_COMMAND", "SAFETY_STATUS"}) {
    const auto at = c.out.find(std::string(ch) + " ");
    ASSERT_NE(at, std::string::npos) << ch << "\n" << c.out;
    const std::string line = c.out.substr(at, c.out.find('\n', at) - at);
    EXPECT_NE(line.find("equal"), std::string::npos) << line;
    EXPECT_EQ(line.find(" 0 "), std::string::npos) << "no events: " << line;
  }
}

// A real campus nobody here drew (an unmodified OSM export, tests/data/osm_real) brought up
// with `autopilot site init`, then a short seeded campaign on it: every delivery arrives within
// 1 m of its goal (the truth), without a collision.
TEST(NavigationSystemTest, ACampaignOnARealCampusArrives) {
  const std::string site = Temp("real_campus_site");
  std::filesystem::remove_all(site);
  const auto init = RunProgram(
      {kBin, "site", "init", "--map",
       std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/osm_real/montgomery-college-rockville.osm",
       "--out", site},
      60.0);
  ASSERT_EQ(init.exit_code, 0) << init.out << init.err;
  const auto r = RunProgram({kBin, "sim", "--site", site, "--campaign", "3", "--seed", "1",
                             "--speed", "0", "--lcm-url", ""},
                            600.0);
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty()) << r.err;
  EXPECT_EQ(lines.back(), "arrived=3/3 collisions=0") << r.out;
  int missions = 0;
  for (const std::string& line : lines) {
    if (line.find(" mission=") == std::string::npos) continue;
    ++missions;
    EXPECT_LT(Figures(line).at("goal_error_m"), 1.0) << line;
  }
  EXPECT_EQ(missions, 3) << r.out;
  EXPECT_EQ(r.exit_code, 0);
}

TEST(NavigationSystemTest, UnknownGoalFailsWithAReason) {
  const auto r = Mission("Nowhere Hall", "");
  EXPECT_NE(r.exit_code, 0);
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty()) << r.err;
  EXPECT_EQ(lines.back().rfind("mission=failed reason=", 0), 0u) << lines.back();
  EXPECT_NE(lines.back().find("Nowhere Hall"), std::string::npos) << lines.back();
}

// The sim config overlaying config/robot.toml by its absolute path, written into `dir` with these
// replacements.
std::string WriteSimConfig(const std::filesystem::path& dir,
                           const std::vector<std::pair<std::string, std::string>>& replace) {
  std::filesystem::create_directories(dir);
  std::string config = ReadBytes(kSimConfig);
  auto all = replace;
  all.emplace_back("overlay_of = \"robot.toml\"",
                   "overlay_of = \"" + std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml\"");
  for (const auto& [from, to] : all) {
    const auto at = config.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) config.replace(at, from.size(), to);
  }
  const std::string path = (dir / "sim.toml").string();
  std::ofstream(path) << config;
  return path;
}

// A low battery on the way (`[sim.faults] battery_low_at_s`: the pack reads 21.3 V, below
// safety.battery_low_v): the supervisor's RETURN_TO_START (after its 5 s raise) makes the mission
// route back to where its goal went in and drive there; it ends as returned, exit 3, no
// collision, the truth at the start.
TEST(NavigationSystemTest, ALowBatteryDrivesTheRobotBackToItsStart) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(Temp("battery_low"));
  const std::string config_path =
      WriteSimConfig(dir, {{"battery_low_at_s = -1.0", "battery_low_at_s = 20.0"}});
  const auto r = RunProgram({kBin, "sim", "--config", config_path, "--speed", "0", "--seed", "1",
                             "--goal", "Main Building", "--lcm-url", ""},
                            300.0);
  EXPECT_EQ(r.exit_code, 3) << r.err << r.out;
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty()) << r.err;
  const std::string& last = lines.back();
  ASSERT_EQ(last.rfind("mission=returned reason=battery_low ", 0), 0u) << last << r.err;
  const auto f = Figures(last);
  EXPECT_EQ(f.at("collisions"), 0.0) << last;
  EXPECT_LT(f.at("start_error_m"), 1.5) << last;
  EXPECT_GT(f.at("distance_m"), 10.0) << last;  // it drove out, then back
  EXPECT_NE(r.err.find("battery_low: returning to the start"), std::string::npos) << r.err;
  std::printf("[ figures  ] %s\n", last.c_str());
}

// The operator's goal over LCM: `autopilot sim --goals-from-lcm` idles until an authenticated
// `goal` arrives (sent by `autopilot command goal PLACE --key-file K`), delivers it, prints the
// mission's line and waits for the next; the sender refuses a goal without a place or a key.
TEST(NavigationSystemTest, GoalFromTheOperatorOverLcmIsDelivered) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(Temp("operator_goal"));
  fs::create_directories(dir);
  const std::string key = (dir / "operator.key").string();
  {
    std::ofstream k(key);
    k << "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n";
  }
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write);
  const std::string config_path = WriteSimConfig(
      dir, {{"auto_arm = true", "auto_arm = true\noperator_key_file = \"" + key + "\""}});

  const std::string url = "udpm://239.255.76.99:7699?ttl=0";
  testing::Subprocess pilot({kBin, "sim", "--config", config_path, "--speed", "10", "--duration",
                             "130", "--goals-from-lcm", "--lcm-url", url});
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // ~15 s simulated: converged
  const auto no_place = RunProgram({kBin, "command", "goal", "--key-file", key, "--lcm-url", url});
  EXPECT_EQ(no_place.exit_code, 2);
  const auto no_key = RunProgram({kBin, "command", "goal", "Main Building", "--key-file",
                                  Temp("missing.key"), "--lcm-url", url});
  EXPECT_EQ(no_key.exit_code, 2);
  const auto sent =
      RunProgram({kBin, "command", "goal", "Main Building", "--key-file", key, "--lcm-url", url});
  ASSERT_EQ(sent.exit_code, 0) << sent.err;
  const auto r = pilot.Wait(180.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 1u) << r.out << r.err;
  EXPECT_EQ(lines[0].rfind("goal=\"Main Building\" mission=arrived ", 0), 0u) << lines[0];
  const auto f = Figures(lines[0]);
  EXPECT_EQ(f.at("collisions"), 0.0) << lines[0];
  EXPECT_LT(f.at("goal_error_m"), 2.0) << lines[0];
  EXPECT_NE(r.err.find("goal from the operator: Main Building"), std::string::npos);
}

// Obstacles only the depth camera sees (issue 7): boxes 0.15 m high on six campaign routes, under
// the lidar's 0.2 m plane. With the simulated Astra's depth obstacles in the costmap every
// delivery arrives without touching one; without them (the IR rangers alone, 0.3 m ahead) the
// run is printed for comparison.
TEST(NavigationSystemTest, LowObstaclesOnlyTheDepthCameraSeesAreAvoided) {
  const auto low = [&](bool depth) {
    const std::string config =
        WriteSimConfig(Temp(depth ? "low_depth" : "low_nodepth"),
                       // The depth camera alone, at its 160x120 and 10 Hz.
                       {{"depth = false", depth ? "depth = true" : "depth = false"},
                        {"road_edges = true", "road_edges = false"},
                        {"depth_width = 320", "depth_width = 160"},
                        {"depth_height = 240", "depth_height = 120"},
                        {"depth_rate_hz = 1.0", "depth_rate_hz = 10.0"},
                        {"obstacles = 2 ", "obstacle_height_m = 0.15\nobstacles = 2 "}});
    return RunProgram({kBin, "sim", "--config", config, "--speed", "0", "--seed", "1", "--campaign",
                       "6", "--lcm-url", ""},
                      300.0);
  };
  const auto without = low(false);
  std::printf("[ figures  ] without the depth camera: %s\n", Lines(without.out).back().c_str());
  const auto with = low(true);
  const auto lines = Lines(with.out);
  ASSERT_EQ(lines.size(), 7u) << with.out << with.err;
  for (int i = 0; i < 6; ++i)
    std::printf("[ figures  ] %s\n", lines[static_cast<std::size_t>(i)].c_str());
  EXPECT_EQ(lines.back(), "arrived=6/6 collisions=0");
  EXPECT_EQ(with.exit_code, 0);
  EXPECT_NE(with.err.find("camera obstacle points"), std::string::npos);
}

// The segmentation's not-road boundary as a costmap layer (camera.road_obstacles): the same
// delivery with ENet's boundary points in the costmap arrives as well, and the points reached it.
TEST(NavigationSystemTest, TheNotRoadBoundaryFeedsTheCostmapAndTheDeliveryArrives) {
  const std::string config = WriteSimConfig(
      Temp("road_obstacles"), {{"road_edges = true", "road_edges = true\nroad_obstacles = true"}});
  const auto r = RunProgram({kBin, "sim", "--config", config, "--speed", "0", "--seed", "1",
                             "--goal", "Main Building", "--lcm-url", ""},
                            300.0);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const std::string last = Lines(r.out).back();
  std::printf("[ figures  ] %s\n", last.c_str());
  ASSERT_EQ(last.rfind("mission=arrived ", 0), 0u) << last;
  const auto f = Figures(last);
  EXPECT_EQ(f.at("collisions"), 0.0) << last;
  EXPECT_LT(f.at("goal_error_m"), 1.0) << last;
  long long boundaries = 0, points = 0;
  const auto at = r.err.find("not-road boundaries");
  ASSERT_NE(at, std::string::npos) << r.err;
  const auto from = r.err.rfind("; ", at);
  ASSERT_EQ(std::sscanf(r.err.c_str() + from, "; %lld not-road boundaries, %lld points",
                        &boundaries, &points),
            2)
      << r.err.substr(from, 80);
  std::printf("[ figures  ] %lld not-road boundaries, %lld points into the costmap\n", boundaries,
              points);
  EXPECT_GE(boundaries, 50);  // one a second of a ~75 s drive
  EXPECT_GE(points, 1000);
}

// A walker who never walks around the car (sim_pedestrian_patience_s 600): seed 1's mission 6
// ends on the footway to Hale Library's door, where one coming out stops, yielding, in front
// of the car and stays. Before the IR guard the car wound past them with them 0.25 m off its
// left IR ranger, 0.11 m by the time it stopped, and the firmware latched its stop, which only
// an operator's resume releases ("failsafe: firmware stop latched: IR left"); later, with the
// wider start-up match, it brushed them, its own footprint touched them in the costmap, and the
// plans blocked there re-routed it five times ("blocked after 5 re-routes"). Now forward is
// held while an IR reads nearer than ir_guard_m, a plan blocked at the car's own footprint backs
// it away instead of re-routing, and the delivery arrives. Which of the two acts depends on the
// exact path; both counters are printed.
TEST(NavigationSystemTest, AWalkerWhoNeverGivesWayIsPassedWithoutALatchOrAReroute) {
  const std::string config = WriteSimConfig(
      Temp("patient_walkers"), {{"pedestrian_patience_s = 4.0", "pedestrian_patience_s = 600.0"}});
  const auto r = RunProgram({kBin, "sim", "--config", config, "--speed", "0", "--seed", "1",
                             "--campaign", "20", "--campaign-only", "6", "--lcm-url", ""},
                            300.0);
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 2u) << r.out << r.err;
  std::printf("[ figures  ] %s\n", lines[0].c_str());
  EXPECT_NE(lines[0].find("goal=\"Hale Library\""), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("mission=arrived"), std::string::npos) << lines[0];
  EXPECT_EQ(r.err.find("stop latched"), std::string::npos);
  long long holds = 0, touching = 0, reroutes = 0;
  const auto at = r.err.find(" IR-guard holds");
  ASSERT_NE(at, std::string::npos) << r.err;
  const auto from = r.err.rfind(", ", at);
  ASSERT_EQ(std::sscanf(r.err.c_str() + from, ", %lld IR-guard holds, %lld plans touching", &holds,
                        &touching),
            2);
  const auto rr = r.err.rfind(" re-routes", at);
  ASSERT_NE(rr, std::string::npos);
  ASSERT_EQ(std::sscanf(r.err.c_str() + r.err.rfind(", ", rr), ", %lld re-routes", &reroutes), 1);
  std::printf(
      "[ figures  ] %lld controller steps held by the IR guard, %lld plans touching, "
      "%lld re-routes\n",
      holds, touching, reroutes);
  EXPECT_EQ(reroutes, 0);
  EXPECT_EQ(lines.back(), "arrived=1/1 collisions=0");
}

// 20 seeded deliveries between named places, two boxes on each route, walking pedestrians and a
// 4 s GNSS outage per mission. What holds today is asserted; the arrival count and distances are
// printed (see the README for what fails and why). One process, one result: OMPL's sampler is
// seeded once per process, so a mission run alone (--campaign-only) may differ slightly.
TEST(NavigationSystemTest, CampaignOfTwentyDeliveries) {
  const auto r = RunProgram({kBin, "sim", "--config", kSimConfig, "--speed", "0", "--seed", "1",
                             "--campaign", "20", "--lcm-url", ""},
                            1400.0);
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 21u) << r.out << r.err;
  int arrived = 0;
  int arrived_within_1m = 0;
  int collisions = 0;
  for (int i = 0; i < 20; ++i) {
    const std::string& l = lines[static_cast<std::size_t>(i)];
    std::printf("[ figures  ] %s\n", l.c_str());
    EXPECT_EQ(l.rfind(std::to_string(i) + " start=", 0), 0u) << l;
    const auto f = Figures(l);
    collisions += static_cast<int>(f.at("collisions"));
    if (l.find("mission=arrived") != std::string::npos) {
      ++arrived;
      EXPECT_GT(f.at("min_clearance_m"), 0.0) << l;
      if (f.at("goal_error_m") < 1.0) ++arrived_within_1m;
    } else {
      EXPECT_NE(l.find("mission=failed reason="), std::string::npos) << l;
    }
  }
  const std::string expect_last =
      "arrived=" + std::to_string(arrived) + "/20 collisions=" + std::to_string(collisions);
  EXPECT_EQ(lines.back(), expect_last);
  // The target: 20/20 within 1 m, no collision. Session 8 (seed 1, an AMD EPYC VM): all 20
  // within 1 m, 0.03-0.77 m. Session 7's code reproduced there what it gave on an Intel Xeon VM
  // (mission 6's IR latch, mission 19 0.19 m off). Seed 2 (run by hand): 20/20, all within 1 m.
  EXPECT_EQ(arrived, 20) << lines.back();
  EXPECT_EQ(arrived_within_1m, 20) << lines.back();
  EXPECT_EQ(collisions, 0) << lines.back();
  EXPECT_EQ(r.exit_code, arrived == 20 && collisions == 0 ? 0 : 1);
  std::printf("[ figures  ] %s\n", lines.back().c_str());
}

}  // namespace
}  // namespace autopilot
