// The whole binary, as a user runs it: flags, config errors, deterministic logs, orderly stop,
// LCM on loopback, replay, and the types jar that lcm-spy decodes with.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <thread>

#include "autopilot/drive_command_t.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/run_info_t.hpp"
#include "autopilot/runtime_stats_t.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "subprocess.hpp"

namespace autopilot {
namespace {

using testing::RunProgram;
using testing::Subprocess;

const std::string kBin = AUTOPILOT_BIN;
const std::string kSimConfig = std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml";
const std::string kRobotConfig = std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml";

std::string Temp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

// Runs `autopilot sim` as fast as possible for `duration` seconds, logging to `path`; true on exit
// 0.
bool SimToLog(const std::string& duration, const std::string& path, const std::string& seed = "1",
              const std::string& speed = "0", const std::string& config = "") {
  std::vector<std::string> args = {kBin,     "sim", "--duration", duration, "--speed",   speed,
                                   "--seed", seed,  "--log",      path,     "--lcm-url", ""};
  if (!config.empty()) {
    args.push_back("--config");
    args.push_back(config);
  }
  return RunProgram(args).exit_code == 0;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// config/sim.toml with these replacements (overlaying config/robot.toml by absolute path), written
// to a temporary file; its path.
std::string SimConfigWith(const std::string& name,
                          std::vector<std::pair<std::string, std::string>> replace) {
  std::string config = ReadBytes(kSimConfig);
  replace.emplace_back(
      "overlay_of = \"robot.toml\"",
      "overlay_of = \"" + std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml\"");
  for (const auto& [from, to] : replace) {
    const auto at = config.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) config.replace(at, from.size(), to);
  }
  const std::string path = Temp(name);
  std::ofstream(path) << config;
  return path;
}

const std::vector<std::pair<std::string, std::string>> kSilentLidar = {
    {"lidar_silent_from_s = -1.0", "lidar_silent_from_s = 4.0"},
    {"lidar_silent_for_s = 0.0", "lidar_silent_for_s = 2.0"}};

// sim.toml without the camera's road segmentation, overlaying robot.toml by its absolute path.
// ENet's floating
// point may round differently on another CPU (oneDNN picks kernels by instruction set); a
// committed byte-exact log must not depend on it.
std::string SimConfigWithoutCamera() {
  std::string config = ReadBytes(std::string(AUTOPILOT_SOURCE_DIR) + "/config/sim.toml");
  const auto set = [&](const std::string& from, const std::string& to) {
    const auto at = config.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) config.replace(at, from.size(), to);
  };
  set("road_edges = true", "road_edges = false");
  set("overlay_of = \"robot.toml\"",
      "overlay_of = \"" + std::string(AUTOPILOT_SOURCE_DIR) + "/config/robot.toml\"");
  std::filesystem::create_directories(Temp("without_camera"));
  const std::string path = Temp("without_camera/sim.toml");  // RUN_INFO names the file
  std::ofstream(path) << config;
  return path;
}

struct Log {
  std::map<std::string, int> events;
  std::vector<runtime_stats_t> stats;
  std::vector<drive_command_t> drive;
  std::vector<run_info_t> info;
};

Log ReadLog(const std::string& path) {
  Log log;
  lcm::LogFile f(path, "r");
  EXPECT_TRUE(f.good()) << path;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    ++log.events[e->channel];
    if (e->channel == "RUNTIME_STATS") {
      log.stats.emplace_back();
      EXPECT_GT(log.stats.back().decode(e->data, 0, e->datalen), 0);
    } else if (e->channel == "DRIVE_COMMAND") {
      log.drive.emplace_back();
      EXPECT_GT(log.drive.back().decode(e->data, 0, e->datalen), 0);
    } else if (e->channel == "RUN_INFO") {
      log.info.emplace_back();
      EXPECT_GT(log.info.back().decode(e->data, 0, e->datalen), 0);
    }
  }
  return log;
}

const task_stats_t* FindTask(const runtime_stats_t& s, const std::string& name) {
  for (const auto& t : s.tasks) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

TEST(AutopilotCliTest, HelpDescribesEverySubcommandAndFlag) {
  const auto top = RunProgram({kBin, "--help"});
  EXPECT_EQ(top.exit_code, 0);
  for (const char* s : {"sim", "run", "replay"}) EXPECT_NE(top.out.find(s), std::string::npos) << s;
  for (const char* cmd : {"sim", "run", "replay"}) {
    const auto r = RunProgram({kBin, cmd, "--help"});
    EXPECT_EQ(r.exit_code, 0) << cmd;
    for (const char* flag : {"--config", "--duration", "--log", "--lcm-url"}) {
      EXPECT_NE(r.out.find(flag), std::string::npos) << cmd << " " << flag;
    }
  }
  EXPECT_NE(RunProgram({kBin, "sim", "--help"}).out.find("--seed"), std::string::npos);
  EXPECT_NE(RunProgram({kBin, "sim", "--help"}).out.find("--speed"), std::string::npos);
  EXPECT_NE(RunProgram({kBin, "replay", "--help"}).out.find("LOG"), std::string::npos);
}

TEST(AutopilotCliTest, BadFlagExitsNonZeroNamingIt) {
  const auto r = RunProgram({kBin, "sim", "--durration", "5"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE((r.out + r.err).find("--durration"), std::string::npos) << r.out << r.err;
  const auto bad_value = RunProgram({kBin, "sim", "--speed", "-3"});
  EXPECT_NE(bad_value.exit_code, 0);
  EXPECT_NE((bad_value.out + bad_value.err).find("--speed"), std::string::npos)
      << bad_value.out << bad_value.err;
  EXPECT_NE(RunProgram({kBin}).exit_code, 0);
  EXPECT_NE(RunProgram({kBin, "fly"}).exit_code, 0);
}

TEST(AutopilotCliTest, BadConfigKeyExitsNonZeroNamingKeyFileAndLine) {
  const std::string path = Temp("bad_config.toml");
  std::ofstream(path) << "[telemetry]\nstats_period_s = 1.0\nlcm_ulr = "
                         "\"udpm://\"\n\n[tasks.drive_gate]\npriority = 120\n";
  const auto r = RunProgram({kBin, "sim", "--config", path, "--duration", "1", "--lcm-url", ""});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(
      r.err.find(path + ":3: unknown key 'telemetry.lcm_ulr' (did you mean 'telemetry.lcm_url'?)"),
      std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(path + ":6: key 'tasks.drive_gate.priority' = 120 is out of range [0, 99]"),
            std::string::npos)
      << r.err;
}

// `autopilot config --values F`: every key as the run reads it, the overlaid robot.toml and the
// defaults included; a key the overlay sets comes from it, the rest from robot.toml.
TEST(AutopilotCliTest, ConfigValuesPrintsWhatARunReads) {
  const auto r = RunProgram({kBin, "config", "--values", kSimConfig});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\nvehicle.wheelbase_m = 0.26\n"), std::string::npos) << r.out;  // robot's
  EXPECT_NE(r.out.find("\nsafety.auto_arm = true\n"), std::string::npos);  // the overlay's
  EXPECT_NE(r.out.find("\nnavigation.route_wall_clearance_m = 0.8\n"), std::string::npos);
  const auto robot = RunProgram({kBin, "config", "--values", kRobotConfig});
  ASSERT_EQ(robot.exit_code, 0) << robot.err;
  EXPECT_NE(robot.out.find("\nsafety.auto_arm = false\n"), std::string::npos);
  const auto missing = RunProgram({kBin, "config", "--values", Temp("no_such.toml")});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("no_such.toml"), std::string::npos) << missing.err;
  EXPECT_EQ(RunProgram({kBin, "config"}).exit_code, 2);
}

TEST(AutopilotCliTest, ShippedConfigsAreValid) {
  for (const std::string& cfg : {kSimConfig, kRobotConfig}) {
    const auto r = RunProgram(
        {kBin, "sim", "--config", cfg, "--duration", "0.5", "--speed", "0", "--lcm-url", ""});
    EXPECT_EQ(r.exit_code, 0) << cfg << "\n" << r.err;
  }
}

TEST(AutopilotSimTest, SameSeedGivesByteIdenticalLogWithTaskStatistics) {
  const std::string a = Temp("a.lcm");
  const std::string b = Temp("b.lcm");
  ASSERT_TRUE(SimToLog("5", a));
  ASSERT_TRUE(SimToLog("5", b));
  const std::string bytes_a = ReadBytes(a);
  ASSERT_FALSE(bytes_a.empty());
  EXPECT_TRUE(bytes_a == ReadBytes(b)) << "logs of the same seed differ";

  const Log log = ReadLog(a);
  // RUNTIME_STATS at 1, 2, 3, 4 s and the final one at the stop (5 s).
  ASSERT_EQ(log.stats.size(), 5u);
  const runtime_stats_t& last = log.stats.back();
  EXPECT_EQ(last.header.publish_time_us, 5'000'000);
  const task_stats_t* gate = FindTask(last, "drive_gate");
  ASSERT_NE(gate, nullptr);
  EXPECT_EQ(gate->activations, 250);  // 50 Hz for 5 s
  EXPECT_EQ(gate->missed_deadlines, 0);
  const task_stats_t* telemetry = FindTask(last, "telemetry");
  ASSERT_NE(telemetry, nullptr);
  EXPECT_EQ(telemetry->activations, 50);
  EXPECT_EQ(log.events.at("DRIVE_COMMAND"), 251);  // and one zero command at the stop
  // Zero until the safety supervisor sees every input, then the scripted test command.
  EXPECT_EQ(log.drive.front().reason,
            "safety: firmware version unknown: no Hello from the firmware");
  EXPECT_FALSE(log.drive.front().enabled);
  EXPECT_GT(
      std::count_if(log.drive.begin(), log.drive.end(), [](const auto& d) { return d.enabled; }),
      50);
  EXPECT_EQ(log.drive.back().reason, "stopped");
  ASSERT_EQ(log.info.size(), 1u);
  EXPECT_EQ(log.info[0].mode, "sim");
  EXPECT_EQ(log.info[0].seed, 1);
  EXPECT_EQ(log.info[0].clock, "virtual");
  EXPECT_EQ(log.info[0].config_name, "sim.toml");
  EXPECT_EQ(log.info[0].config_hash.size(), 16u);

  // Pacing does not change what happens on the virtual clock.
  const std::string paced = Temp("paced.lcm");
  ASSERT_TRUE(SimToLog("5", paced, "1", "50"));
  EXPECT_TRUE(bytes_a == ReadBytes(paced)) << "--speed 50 and --speed 0 logs differ";
}

TEST(AutopilotCliTest, SimAsFastAsPossibleNeedsADuration) {
  const auto r = RunProgram({kBin, "sim", "--speed", "0", "--lcm-url", ""});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--duration"), std::string::npos) << r.err;
}

TEST(AutopilotReplayTest, RefusesToOverwriteTheLogItReplays) {
  const std::string in = Temp("precious.lcm");
  ASSERT_TRUE(SimToLog("1", in));
  const std::string before = ReadBytes(in);
  const auto r = RunProgram({kBin, "replay", in, "--log", in, "--lcm-url", ""});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("is the log being replayed"), std::string::npos) << r.err;
  EXPECT_EQ(ReadBytes(in), before);
}

// The decoded log: what a reviewer reads when behaviour changes. One line per event; the 50 and
// 100 Hz channels every 10th message (by sequence number), the others every message.
std::string Summarize(const std::string& path) {
  std::ostringstream out;
  lcm::LogFile f(path, "r");
  char line[320];
  const auto every_tenth = [](std::int64_t seq) { return seq % 10 == 0; };
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    std::ostringstream ev;
    ev << e->timestamp << " " << e->channel;
    bool keep = true;
    if (e->channel == "DRIVE_COMMAND" || e->channel == "CONTROL_COMMAND") {
      drive_command_t d;
      d.decode(e->data, 0, e->datalen);
      keep = every_tenth(d.header.seq);
      std::snprintf(
          line, sizeof(line), " seq=%lld enabled=%d speed_mps=%.3f steering_rad=%.3f reason=\"%s\"",
          static_cast<long long>(d.header.seq), d.enabled ? 1 : 0, static_cast<double>(d.speed_mps),
          static_cast<double>(d.steering_rad), d.reason.c_str());
      ev << line;
    } else if (e->channel == "RUNTIME_STATS") {
      runtime_stats_t st;
      st.decode(e->data, 0, e->datalen);
      ev << " seq=" << st.header.seq << " uptime_us=" << st.uptime_us
         << " tap_dropped=" << st.log_tap_dropped;
      for (const auto& t : st.tasks) {
        ev << "\n  task " << t.name << " activations=" << t.activations
           << " overruns=" << t.overruns << " missed=" << t.missed_deadlines;
      }
      for (const auto& c : st.channels) {
        std::snprintf(line, sizeof(line), "\n  channel %s published=%lld dropped=%lld rate_hz=%.2f",
                      c.name.c_str(), static_cast<long long>(c.published),
                      static_cast<long long>(c.dropped), c.rate_hz);
        ev << line;
      }
    } else if (e->channel == "SCAN") {
      scan_t sc;
      sc.decode(e->data, 0, e->datalen);
      std::snprintf(line, sizeof(line), " seq=%lld samples=%d complete=%d frequency_hz=%.2f",
                    static_cast<long long>(sc.header.seq), sc.num_samples, sc.complete ? 1 : 0,
                    static_cast<double>(sc.scan_frequency_hz));
      ev << line;
    } else if (e->channel == "GNSS_FIX") {
      gnss_fix_t g;
      g.decode(e->data, 0, e->datalen);
      std::snprintf(line, sizeof(line),
                    " seq=%lld fix=%d east_m=%.2f north_m=%.2f hdop=%.2f sats=%d",
                    static_cast<long long>(g.header.seq), g.has_fix ? 1 : 0, g.east_m, g.north_m,
                    static_cast<double>(g.hdop), g.sats_used);
      ev << line;
    } else if (e->channel == "SIM_TRUTH") {
      sim_truth_t t;
      t.decode(e->data, 0, e->datalen);
      std::snprintf(line, sizeof(line),
                    " x_m=%.3f y_m=%.3f yaw_rad=%.3f speed_mps=%.3f collided=%d", t.x_m, t.y_m,
                    t.yaw_rad, static_cast<double>(t.speed_mps), t.collided ? 1 : 0);
      ev << line;
    } else if (e->channel == "SAFETY_STATUS") {
      safety_status_t st;
      st.decode(e->data, 0, e->datalen);
      keep = every_tenth(st.header.seq);
      ev << " seq=" << st.header.seq << " allowed=" << (st.drive_allowed ? 1 : 0) << " reason=\""
         << st.reason << "\"";
    } else if (e->channel == "IMU") {
      imu_t m{};
      m.decode(e->data, 0, e->datalen);
      keep = every_tenth(m.header.seq);
      std::snprintf(line, sizeof(line), " seq=%lld accel_z_mps2=%.3f gyro_z_radps=%.4f",
                    static_cast<long long>(m.header.seq), static_cast<double>(m.accel_mps2[2]),
                    static_cast<double>(m.gyro_radps[2]));
      ev << line;
    } else if (e->channel == "MEGA_STATE") {
      mega_state_t m{};
      m.decode(e->data, 0, e->datalen);
      keep = every_tenth(m.header.seq);
      std::snprintf(line, sizeof(line), " seq=%lld state=%s duty=%.3f battery_main_v=%.2f",
                    static_cast<long long>(m.header.seq), m.firmware_state_name.c_str(),
                    static_cast<double>(m.motor_duty), static_cast<double>(m.battery_main_v));
      ev << line;
    } else if (e->channel == "POSE_ESTIMATE") {
      pose_estimate_t m;
      m.decode(e->data, 0, e->datalen);
      keep = every_tenth(m.header.seq);
      std::snprintf(line, sizeof(line),
                    " seq=%lld x_m=%.3f y_m=%.3f yaw_rad=%.4f speed_mps=%.3f std_m=%.3f "
                    "converged=%d status=\"%s\"",
                    static_cast<long long>(m.header.seq), m.x_m, m.y_m, m.yaw_rad,
                    static_cast<double>(m.speed_mps), static_cast<double>(m.position_std_m),
                    m.converged ? 1 : 0, m.status.c_str());
      ev << line;
    } else if (e->channel == "LIDAR_ODOMETRY") {
      lidar_odometry_t m;
      m.decode(e->data, 0, e->datalen);
      std::snprintf(
          line, sizeof(line),
          " seq=%lld valid=%d dx_m=%.4f dy_m=%.4f dyaw_rad=%.5f keyscan=%d quality=\"%s\"",
          static_cast<long long>(m.header.seq), m.header.valid ? 1 : 0, m.dx_m, m.dy_m, m.dyaw_rad,
          m.new_keyscan ? 1 : 0, m.quality.c_str());
      ev << line;
    } else if (e->channel == "MAP_MATCH" || e->channel == "ROAD_MATCH") {
      map_match_t m;
      m.decode(e->data, 0, e->datalen);
      std::snprintf(
          line, sizeof(line),
          " seq=%lld valid=%d x_m=%.3f y_m=%.3f yaw_rad=%.4f inliers=%d/%d quality=\"%s\"",
          static_cast<long long>(m.header.seq), m.header.valid ? 1 : 0, m.x_m, m.y_m, m.yaw_rad,
          m.inliers, m.num_points, m.quality.c_str());
      ev << line;
    } else if (e->channel == "RUN_INFO") {
      run_info_t info;
      info.decode(e->data, 0, e->datalen);
      ev << " mode=" << info.mode << " seed=" << info.seed << " config=" << info.config_name
         << " clock=" << info.clock;
    } else {
      ev << " bytes=" << e->datalen;
    }
    if (keep) out << ev.str() << "\n";
  }
  return out.str();
}

// Behaviour changes show as diffs: the 5 s sim log against its committed decode. After an
// intended change: AUTOPILOT_UPDATE_EXPECTED=1 ctest -R MatchesCommitted, review the diff, commit.
TEST(AutopilotSimTest, LogMatchesCommittedExpectedOutput) {
  const std::string path = Temp("expected_run.lcm");
  ASSERT_TRUE(SimToLog("5", path, "1", "0", SimConfigWithoutCamera()));
  const std::string actual = Summarize(path);
  const std::string expected_path =
      std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/sim_5s_seed1/expected.txt";
  if (std::getenv("AUTOPILOT_UPDATE_EXPECTED") != nullptr) {
    std::ofstream(expected_path) << actual;
    GTEST_SKIP() << "wrote " << expected_path;
  }
  const std::string expected = ReadBytes(expected_path);
  ASSERT_FALSE(expected.empty()) << expected_path << " is missing";
  if (actual != expected) {
    std::ofstream(Temp("actual.txt")) << actual;
    FAIL() << "the sim log changed: diff " << expected_path << " " << Temp("actual.txt");
  }
}

TEST(AutopilotLcmTest, LcmLogplayerReplaysALogToSubscribers) {
  const std::string path = Temp("player.lcm");
  ASSERT_TRUE(SimToLog("3", path));
  const std::string url = "udpm://239.255.76.98:7698?ttl=0";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  struct Handler {
    std::vector<std::int64_t> uptimes;
    void OnStats(const lcm::ReceiveBuffer*, const std::string&, const runtime_stats_t* s) {
      uptimes.push_back(s->uptime_us);
    }
  } h;
  lcm.subscribe("RUNTIME_STATS", &Handler::OnStats, &h);
  Subprocess player({LCM_LOGPLAYER, "--speed=4", "--lcm-url=" + url, path});
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (std::chrono::steady_clock::now() < until && h.uptimes.size() < 3) lcm.handleTimeout(100);
  player.Wait(5.0);
  EXPECT_EQ(h.uptimes, (std::vector<std::int64_t>{1'000'000, 2'000'000, 3'000'000}));
}

// The simulator runs the world, the vehicle under the scripted command, every simulated device
// and every real driver: telemetry shows each sensor channel at its nominal rate.
TEST(AutopilotSimTest, TelemetryShowsEverySensorChannelAtItsNominalRate) {
  const std::string path = Temp("rates.lcm");
  ASSERT_TRUE(SimToLog("6", path));
  const Log log = ReadLog(path);
  ASSERT_GE(log.stats.size(), 5u);
  const runtime_stats_t& s = log.stats[4];  // the window from 4 to 5 s
  std::map<std::string, channel_stats_t> by_name;
  for (const auto& c : s.channels) by_name[c.name] = c;
  const std::vector<std::pair<std::string, double>> nominal = {
      {"SCAN", 7.0},           {"IMU", 100.0},           {"MEGA_STATE", 100.0},
      {"GNSS_FIX", 5.0},       {"SIM_TRUTH", 10.0},      {"LIDAR_STATS", 1.0},
      {"GNSS_STATS", 1.0},     {"LINK_STATS", 1.0},      {"SAFETY_STATUS", 100.0},
      {"DRIVE_COMMAND", 50.0}, {"CONTROL_COMMAND", 50.0}};
  for (const auto& [name, rate] : nominal) {
    ASSERT_EQ(by_name.count(name), 1u) << name;
    EXPECT_NEAR(by_name[name].rate_hz, rate, rate * 0.15 + 0.01) << name;
    EXPECT_DOUBLE_EQ(by_name[name].nominal_rate_hz, rate) << name;
  }
  EXPECT_EQ(by_name["LIDAR_RX"].dropped, 0);
  EXPECT_EQ(by_name["LINK_RX"].dropped, 0);
}

TEST(AutopilotSimTest, TheSeedIsRecorded) {
  const std::string c = Temp("c.lcm");
  ASSERT_TRUE(SimToLog("1", c, "7"));
  const Log log = ReadLog(c);
  ASSERT_EQ(log.info.size(), 1u);
  EXPECT_EQ(log.info[0].seed, 7);
}

// RUNTIME_STATS messages in a log being written (0 while it does not exist yet; a half-written
// last event ends the read).
int StatsSoFar(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return 0;
  lcm::LogFile f(path, "r");
  if (!f.good()) return 0;
  int n = 0;
  while (const lcm::LogEvent* e = f.readNextEvent()) n += e->channel == "RUNTIME_STATS" ? 1 : 0;
  return n;
}

// SIGINT/SIGTERM: drive output to zero first, then the tasks, then the log; within a second.
void ExpectOrderlyStop(const std::vector<std::string>& argv, const std::string& log_path, int sig,
                       const std::string& config_name) {
  // A log left by an earlier run would hold statistics before this one has started.
  std::filesystem::remove(log_path);
  Subprocess p(argv);
  // Past the 1 s statistics even when loading the binary's libraries (libtorch, MRPT, PCL)
  // takes a second or two on a loaded machine (CI's -j2 once took longer than 2.5 s): at least
  // 2.5 s, then until the log holds the first statistics, at most 10 s.
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  for (int i = 0; i < 30 && StatsSoFar(log_path) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  const auto asked = std::chrono::steady_clock::now();
  p.Signal(sig);
  const auto r = p.Wait(5.0);
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_LT(took_s, 1.0);
  const Log log = ReadLog(log_path);
  ASSERT_FALSE(log.drive.empty());
  EXPECT_FALSE(log.drive.back().enabled);
  EXPECT_GE(log.stats.size(), 2u);  // at 1 s and the final one
  ASSERT_EQ(log.info.size(), 1u);
  EXPECT_EQ(log.info[0].config_name, config_name);  // each subcommand's own default config
}

TEST(AutopilotStopTest, SigtermStopsSimInOrderWithinOneSecond) {
  const std::string path = Temp("stop_sim.lcm");
  ExpectOrderlyStop({kBin, "sim", "--speed", "1", "--log", path, "--lcm-url", ""}, path, SIGTERM,
                    "sim.toml");
}

TEST(AutopilotStopTest, SigintStopsRunInOrderWithinOneSecond) {
  const std::string path = Temp("stop_run.lcm");
  ExpectOrderlyStop({kBin, "run", "--log", path, "--lcm-url", ""}, path, SIGINT, "robot.toml");
}

TEST(AutopilotLcmTest, TelemetryReachesASubscriberOnLoopback) {
  // A private multicast group and port so parallel tests do not hear each other.
  const std::string url = "udpm://239.255.76.99:7699?ttl=0";
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  struct Handler {
    int stats = 0;
    int drive = 0;
    void OnStats(const lcm::ReceiveBuffer*, const std::string&, const runtime_stats_t* s) {
      if (s->num_tasks >= 2) ++stats;
    }
    void OnDrive(const lcm::ReceiveBuffer*, const std::string&, const drive_command_t*) { ++drive; }
  } h;
  lcm.subscribe("RUNTIME_STATS", &Handler::OnStats, &h);
  lcm.subscribe("DRIVE_COMMAND", &Handler::OnDrive, &h);
  Subprocess p({kBin, "sim", "--speed", "1", "--duration", "2.5", "--lcm-url", url});
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (std::chrono::steady_clock::now() < until && h.stats < 2) lcm.handleTimeout(100);
  EXPECT_EQ(p.Wait(5.0).exit_code, 0);
  EXPECT_GE(h.stats, 2);
  EXPECT_GT(h.drive, 50);
}

TEST(AutopilotReplayTest, ReplaysASimLogAndRecomputesItsOwnChannels) {
  const std::string in = Temp("replay_in.lcm");
  const std::string out = Temp("replay_out.lcm");
  ASSERT_TRUE(SimToLog("3", in));
  const auto r = RunProgram({kBin, "replay", in, "--log", out, "--lcm-url", ""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("RUNTIME_STATS"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("recomputed"), std::string::npos) << r.out;
  const Log log = ReadLog(out);
  ASSERT_FALSE(log.stats.empty());
  EXPECT_NE(FindTask(log.stats.back(), "replay_source"), nullptr);
  ASSERT_EQ(log.info.size(), 1u);
  EXPECT_EQ(log.info[0].mode, "replay");
  // A missing log is a clear error.
  const auto missing = RunProgram({kBin, "replay", Temp("nope.lcm")});
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE((missing.out + missing.err).find("nope.lcm"), std::string::npos);
}

// Replay re-runs the logged run: a sim log with a fault in it (the lidar silent for 2 s) comes
// back byte for byte on every channel the process computes, the supervisor's refusal included;
// a changed estimator setting shows as a difference, named by `autopilot compare`.
TEST(AutopilotReplayTest, ReplayReproducesTheLoggedOutputsByteForByte) {
  const std::string config_path = SimConfigWith("replay_fault.toml", kSilentLidar);
  const std::string in = Temp("replay_fault_in.lcm");
  const std::string out = Temp("replay_fault_out.lcm");
  ASSERT_TRUE(SimToLog("9", in, "2", "0", config_path));
  const auto r =
      RunProgram({kBin, "replay", in, "--config", config_path, "--log", out, "--lcm-url", ""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("x real time"), std::string::npos) << r.out;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  const auto same = RunProgram({kBin, "compare", in, out});
  EXPECT_EQ(same.exit_code, 0) << same.out << same.err;
  for (const char* ch : {"POSE_ESTIMATE", "LIDAR_ODOMETRY", "MAP_MATCH", "CONTROL_COMMAND",
                         "DRIVE_COMMAND", "SAFETY_STATUS"}) {
    const auto at = same.out.find(std::string(ch) + " ");
    ASSERT_NE(at, std::string::npos) << ch << "\n" << same.out;
    const std::string line = same.out.substr(at, same.out.find('\n', at) - at);
    EXPECT_NE(line.find("equal"), std::string::npos) << line;
    EXPECT_EQ(line.find(" 0 "), std::string::npos) << "no events: " << line;
  }
  // The refusal while the lidar was silent is among what came back.
  bool refused = false;
  lcm::LogFile f(out, "r");
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel != "SAFETY_STATUS") continue;
    safety_status_t st{};
    st.decode(e->data, 0, e->datalen);
    refused |= st.reason.rfind("lidar lost: SCAN silent for", 0) == 0;
  }
  EXPECT_TRUE(refused);

  // Another estimator setting: replay warns, and the estimate differs from the logged one.
  auto other_settings = kSilentLidar;
  other_settings.emplace_back("motor_speed_stddev_mps = 0.1", "motor_speed_stddev_mps = 0.3");
  const std::string other_path = SimConfigWith("replay_other.toml", other_settings);
  const std::string other = Temp("replay_other_out.lcm");
  const auto o =
      RunProgram({kBin, "replay", in, "--config", other_path, "--log", other, "--lcm-url", ""});
  ASSERT_EQ(o.exit_code, 0) << o.err;
  EXPECT_NE(o.err.find("is not the config of the logged run"), std::string::npos) << o.err;
  const auto differs = RunProgram({kBin, "compare", in, other, "--channels", "POSE_ESTIMATE"});
  EXPECT_EQ(differs.exit_code, 1) << differs.out;
  EXPECT_NE(differs.out.find("POSE_ESTIMATE"), std::string::npos) << differs.out;
  EXPECT_NE(differs.out.find("differs: event"), std::string::npos) << differs.out;
}

TEST(AutopilotReplayTest, TruncatedLogIsReplayedUpToTheDamage) {
  const std::string in = Temp("whole.lcm");
  ASSERT_TRUE(SimToLog("2", in));
  const std::string bytes = ReadBytes(in);
  const std::string cut = Temp("cut.lcm");
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3) << "garbage";
  const auto r = RunProgram({kBin, "replay", cut, "--lcm-url", ""});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("DRIVE_COMMAND"), std::string::npos) << r.out;
}

TEST(AutopilotLcmSpyTest, TypesJarDecodesEveryChannelOfTheLog) {
  const std::string path = Temp("spy.lcm");
  ASSERT_TRUE(SimToLog("2", path));
  const std::string cp = std::string(LCM_JAR) + ":" + MSGS_JAR + ":" + DECODE_CHECK_DIR;
  const auto r = RunProgram({JAVA_BIN, "-cp", cp, "DecodeLog", MSGS_JAR, path}, 120.0);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* ch :
       {"RUNTIME_STATS autopilot.runtime_stats_t", "DRIVE_COMMAND autopilot.drive_command_t",
        "RUN_INFO autopilot.run_info_t"}) {
    EXPECT_NE(r.out.find(ch), std::string::npos) << ch << "\n" << r.out;
  }
}

// A delivery's log holds what navigation decided: the route (ROUTE), the local plans
// (LOCAL_PATH) and the mission's state (MISSION_STATE), and the jar decodes them as lcm-spy
// does. 25 s of the Main Building delivery: converged, routed and driving.
TEST(AutopilotLcmSpyTest, TypesJarDecodesTheNavigationChannelsOfADelivery) {
  const std::string path = Temp("spy_mission.lcm");
  const auto run = RunProgram({kBin, "sim", "--duration", "25", "--speed", "0", "--seed", "1",
                               "--goal", "Main Building", "--log", path, "--lcm-url", ""},
                              120.0);
  // Stopped by --duration before the goal: a failed mission, the log complete.
  ASSERT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.out.find("stopped before the mission ended"), std::string::npos) << run.out;
  const std::string cp = std::string(LCM_JAR) + ":" + MSGS_JAR + ":" + DECODE_CHECK_DIR;
  const auto r = RunProgram({JAVA_BIN, "-cp", cp, "DecodeLog", MSGS_JAR, path}, 120.0);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* ch : {"ROUTE autopilot.route_t", "LOCAL_PATH autopilot.local_path_t",
                         "MISSION_STATE autopilot.mission_state_t"}) {
    EXPECT_NE(r.out.find(ch), std::string::npos) << ch << "\n" << r.out;
  }
  EXPECT_EQ(r.out.find("DECODE FAILED"), std::string::npos) << r.out;
}

// `autopilot tasks`: the table as the sim config runs it with a mission, checked as wiring:
// the navigation rows with their channels, the script (no mission) and the robot's camera
// driver (sim renders frames) absent.
TEST(AutopilotTasksTest, PrintsTheTableAsTheConfigRunsIt) {
  const auto r = RunProgram({kBin, "tasks"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* row :
       {"local_planner      10 Hz", "ROUTE, POSE_ESTIMATE, COSTMAP -> LOCAL_PATH",
        "mission            10 Hz", "-> ROUTE, MISSION_STATE", "ekf                each IMU",
        "lidar_odometry     each SCAN", "safety_supervisor  100 Hz"}) {
    EXPECT_NE(r.out.find(row), std::string::npos) << row << "\n" << r.out;
  }
  EXPECT_EQ(r.out.find("sim_script"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("camera_driver"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// systemd's notify protocol, with this test in systemd's place: a datagram socket named by
// NOTIFY_SOCKET, and WATCHDOG_USEC as systemd sets it for WatchdogSec=.
TEST(AutopilotServiceTest, NotifiesReadyAndFeedsTheWatchdogWhileAlive) {
  const std::string sock_path = Temp("notify.sock");
  ::unlink(sock_path.c_str());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(sock_path.size(), sizeof(addr.sun_path));
  std::copy(sock_path.begin(), sock_path.end(), addr.sun_path);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);

  ::setenv("NOTIFY_SOCKET", sock_path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "400000", 1);  // pings expected every 0.2 s
  Subprocess p({kBin, "run", "--duration", "1.5", "--lcm-url", ""});
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");

  std::vector<std::string> messages;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(4);
  while (std::chrono::steady_clock::now() < until) {
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, 100) <= 0) continue;
    char buf[512];
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n > 0) messages.emplace_back(buf, static_cast<std::size_t>(n));
    if (!messages.empty() && messages.back().find("STOPPING=1") != std::string::npos) break;
  }
  EXPECT_EQ(p.Wait(5.0).exit_code, 0);
  ::close(fd);
  ::unlink(sock_path.c_str());

  ASSERT_FALSE(messages.empty());
  EXPECT_NE(messages.front().find("READY=1"), std::string::npos) << messages.front();
  const auto pings = std::count_if(messages.begin(), messages.end(), [](const std::string& m) {
    return m.find("WATCHDOG=1") != std::string::npos;
  });
  EXPECT_GE(pings, 4) << "1.5 s of run at one ping per 0.2 s";
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

TEST(AutopilotDecodeTest, NmeaCaptureThroughTheRealDriver) {
  const auto r =
      RunProgram({kBin, "decode", "nmea",
                  std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/neo-m8n.log"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 25u);
  EXPECT_EQ(lines.back(), "sentences=293 fixes=24 bad_checksum=0 skipped_bytes=162");
  // The first epoch is a lone GLL (no date yet); the next carries RMC's date.
  EXPECT_NE(lines[1].find("\"time\":\"2015-03-18T17:19:26.000Z\""), std::string::npos) << lines[1];
}

TEST(AutopilotDecodeTest, YdlidarCaptureFromTheEmitter) {
  drivers::X4Emitter emitter;
  std::vector<drivers::X4Chunk> chunks;
  emitter.OnHostBytes(drivers::EncodeX4Command(drivers::X4Command::kStartScan), 0, &chunks);
  emitter.Advance(
      1'000'000, [](double) { return 2.5; }, &chunks);
  std::string bytes;
  for (const auto& c : chunks) bytes.append(c.bytes.begin(), c.bytes.end());
  bytes.insert(bytes.size() / 2, "garbage in the middle");
  const std::string path = Temp("x4.bin");
  std::ofstream(path, std::ios::binary) << bytes;
  const auto r = RunProgram({kBin, "decode", "ydlidar", path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_GE(lines.size(), 6u);
  EXPECT_NE(lines[1].find("\"min_range_m\":2.4"), std::string::npos) << lines[1];
  EXPECT_NE(lines.back().find("resyncs=1"), std::string::npos) << lines.back();
}

TEST(AutopilotDecodeTest, LinkCaptureAndAMissingFile) {
  const auto r = RunProgram(
      {kBin, "decode", "link",
       std::string(AUTOPILOT_SOURCE_DIR) + "/tests/drivers/link/corpus/telemetry_stream"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines.back().rfind("frames=5 bad_crc=0", 0), 0u) << lines.back();
  const auto missing = RunProgram({kBin, "decode", "link", Temp("nope.bin")});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("nope.bin"), std::string::npos);
  EXPECT_NE(RunProgram({kBin, "decode", "gps", "x"}).exit_code, 0);
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// Fault injection from the sim config: the lidar goes silent for 2 s. The safety supervisor
// names it, the drive gate commands zero, and driving resumes when the scans come back.
TEST(AutopilotFaultTest, SilentLidarStopsTheRobotWithAReadableReason) {
  const std::string config_path = SimConfigWith("silent_lidar.toml", kSilentLidar);
  const std::string log_path = Temp("silent_lidar.lcm");
  const auto r = RunProgram({kBin, "sim", "--config", config_path, "--duration", "9", "--speed",
                             "0", "--log", log_path, "--lcm-url", ""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lcm::LogFile f(log_path, "r");
  bool saw_reason = false;
  std::int64_t enabled_during = 0;
  std::int64_t enabled_after = 0;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel == "SAFETY_STATUS") {
      safety_status_t s{};
      s.decode(e->data, 0, e->datalen);
      if (s.reason.rfind("lidar lost: SCAN silent for", 0) == 0) saw_reason = true;
    } else if (e->channel == "DRIVE_COMMAND") {
      drive_command_t d{};
      d.decode(e->data, 0, e->datalen);
      const double t = core::ToSeconds(d.header.publish_time_us);
      if (t > 4.6 && t < 6.0 && d.enabled) ++enabled_during;
      if (t > 6.5 && t < 8.0 && d.enabled) ++enabled_after;
    }
  }
  EXPECT_TRUE(saw_reason);
  EXPECT_EQ(enabled_during, 0);
  EXPECT_GT(enabled_after, 10);
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// The operator's e-stop over LCM is honoured without authentication; a command without a valid
// HMAC is rejected and counted.
TEST(AutopilotOperatorTest, EstopOverLcmStopsTheRobotAndUnsignedCommandsAreRejected) {
  const std::string url = "udpm://239.255.76.97:7697?ttl=0";
  const std::string log_path = Temp("estop.lcm");
  Subprocess p(
      {kBin, "sim", "--speed", "1", "--duration", "6", "--lcm-url", url, "--log", log_path});
  lcm::LCM lcm(url);
  ASSERT_TRUE(lcm.good());
  std::this_thread::sleep_for(std::chrono::milliseconds(4500));  // armed and driving by now
  operator_command_t unsigned_arm{};
  unsigned_arm.command = "arm";
  unsigned_arm.counter = 1;
  lcm.publish("OPERATOR_COMMAND", &unsigned_arm);
  // The operator's tool: `autopilot estop`.
  const auto sent = RunProgram({kBin, "estop", "--lcm-url", url, "--source", "test pendant"});
  EXPECT_EQ(sent.exit_code, 0) << sent.err;
  ASSERT_EQ(p.Wait(10.0).exit_code, 0);

  lcm::LogFile f(log_path, "r");
  std::int64_t estop_at = -1;
  bool drove_before = false;
  std::int64_t enabled_after = 0;
  std::int64_t rejected = 0;
  std::string last_result;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel == "SAFETY_STATUS") {
      safety_status_t s{};
      s.decode(e->data, 0, e->datalen);
      if (estop_at < 0 && s.reason == "e-stop engaged by test pendant")
        estop_at = s.header.publish_time_us;
      rejected = s.commands_rejected;
      last_result = s.last_command_result;
    } else if (e->channel == "DRIVE_COMMAND") {
      drive_command_t d{};
      d.decode(e->data, 0, e->datalen);
      if (estop_at < 0 && d.enabled) drove_before = true;
      if (estop_at >= 0 && d.header.publish_time_us > estop_at && d.enabled) ++enabled_after;
    }
  }
  EXPECT_TRUE(drove_before);
  ASSERT_GE(estop_at, 0) << "the e-stop never showed in SAFETY_STATUS";
  EXPECT_EQ(enabled_after, 0);
  EXPECT_EQ(rejected, 1);
  EXPECT_EQ(last_result, "rejected: no operator key configured (safety.operator_key_file)");
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// The real firmware in the loop: the ELF of the normal build runs in simavr in place of the
// simulator's Mega model, and the robot drives under the scripted command through it.
TEST(AutopilotFirmwareTest, SimRunsTheRealFirmwareInTheLoop) {
  const std::string elf = AUTOPILOT_FIRMWARE_ELF_PATH;
  if (elf.empty() || !std::filesystem::exists(elf))
    GTEST_SKIP() << "no firmware ELF (avr-gcc missing)";
  const std::string log_path = Temp("firmware_sim.lcm");
  const auto r = RunProgram({kBin, "sim", "--firmware", elf, "--duration", "10", "--speed", "0",
                             "--log", log_path, "--lcm-url", ""},
                            120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  lcm::LogFile f(log_path, "r");
  std::string version;
  bool armed_seen = false;
  double max_speed = 0.0;
  bool collided = false;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel == "MEGA_STATE") {
      mega_state_t m{};
      m.decode(e->data, 0, e->datalen);
      version = m.firmware_version;
      armed_seen |= m.firmware_state_name == "armed";
    } else if (e->channel == "SIM_TRUTH") {
      sim_truth_t t{};
      t.decode(e->data, 0, e->datalen);
      max_speed = std::max(max_speed, static_cast<double>(t.speed_mps));
      collided |= t.collided;
    }
  }
  EXPECT_EQ(version, "0.1.0");  // the firmware's own Hello
  EXPECT_TRUE(armed_seen);
  EXPECT_GT(max_speed, 0.25);  // the firmware's PWM drove the simulated motor
  EXPECT_FALSE(collided);
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// "key=value key=value" of a last line into numbers.
std::map<std::string, double> Figures(const std::string& line) {
  std::map<std::string, double> out;
  std::istringstream in(line);
  for (std::string kv; in >> kv;) {
    const auto eq = kv.find('=');
    if (eq != std::string::npos) out[kv.substr(0, eq)] = std::stod(kv.substr(eq + 1));
  }
  return out;
}

TEST(AutopilotEvalTest, LandmarksOnTheCommittedFigureEight) {
  const std::string out_csv = Temp("est.csv");
  const auto r = RunProgram({kBin, "eval", "landmarks", "--dir",
                             std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/landmarks_figure8",
                             "--out", out_csv});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto lines = Lines(r.out);
  ASSERT_FALSE(lines.empty());
  const auto f = Figures(lines.back());
  // Thresholds: 8 landmarks, r_var 0.01 m^2, b_var 0.001 rad^2, 20 % dropouts.
  EXPECT_LT(f.at("rmse_pos_m"), 0.06);
  EXPECT_LT(f.at("rmse_th_rad"), 0.025);
  EXPECT_EQ(Lines(ReadBytes(out_csv)).size(), 802u);  // header + 801 steps
  EXPECT_NE(RunProgram({kBin, "eval", "landmarks", "--dir", Temp("")}).exit_code,
            0);  // no files there
}

TEST(AutopilotEvalTest, IcpOnTheCommittedSyntheticCarmenLog) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/carmen_synthetic_room";
  const auto r = RunProgram(
      {kBin, "eval", "icp", "--carmen", dir + "/room.clf", "--relations", dir + "/room.relations"},
      120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto f = Figures(Lines(r.out).back());
  EXPECT_LT(f.at("icp_trans_m"), 0.006);
  EXPECT_LT(f.at("icp_rot_deg"), 0.1);
  EXPECT_LT(f.at("icp_trans_m"), 0.5 * f.at("odom_trans_m"));
}

// `map build` on the committed synthetic log: a map_server map and the trajectory it was
// drawn from, one pose per scan.
TEST(AutopilotEvalTest, MapBuildWritesAMapServerMapOfTheSyntheticRoom) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/carmen_synthetic_room";
  const std::string out = Temp("room_map");
  const auto r =
      RunProgram({kBin, "map", "build", "--carmen", dir + "/room.clf", "--out", out}, 120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("wrote " + out + "/map.pgm"), std::string::npos) << r.out;
  const std::string yaml = ReadBytes(out + "/map.yaml");
  EXPECT_NE(yaml.find("image: map.pgm"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("resolution: 0.050000"), std::string::npos) << yaml;
  const std::string pgm = ReadBytes(out + "/map.pgm");
  ASSERT_GT(pgm.size(), 100u);
  EXPECT_EQ(pgm.substr(0, 2), "P5");
  const auto log_lines = Lines(ReadBytes(dir + "/room.clf"));
  const auto scans = std::count_if(log_lines.begin(), log_lines.end(),
                                   [](const std::string& l) { return l.rfind("FLASER", 0) == 0; });
  EXPECT_EQ(static_cast<std::ptrdiff_t>(Lines(ReadBytes(out + "/trajectory.txt")).size()), scans);
  EXPECT_NE(RunProgram({kBin, "map", "build", "--carmen", dir + "/room.clf"}).exit_code, 0);
}

// The real MIT CSAIL log (Kuemmerle et al. 2009), when ../shared/data is there: the first 300
// scans, to keep the test fast; the README quotes the whole log.
TEST(AutopilotEvalTest, IcpOnTheMitCsailLogWhenPresent) {
  const std::string dir = std::string(AUTOPILOT_SOURCE_DIR) + "/../shared/data/carmen/mit-csail";
  if (!std::filesystem::exists(dir + "/mit-csail.clf"))
    GTEST_SKIP() << "../shared/data not present";
  const auto r = RunProgram({kBin, "eval", "icp", "--carmen", dir + "/mit-csail.clf", "--relations",
                             dir + "/mit-csail.relations", "--max-scans", "300"},
                            120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  const auto f = Figures(Lines(r.out).back());
  EXPECT_LT(f.at("icp_rot_deg"), f.at("odom_rot_deg"));
  EXPECT_LT(f.at("icp_trans_m"), f.at("odom_trans_m"));
}

}  // namespace
}  // namespace autopilot

namespace autopilot {
namespace {

// robot.toml (its depth camera on) with `value` in place of its [camera] line `line`, paths
// absolute.
std::string RobotConfigWithCamera(const std::string& name, const std::string& line,
                                  const std::string& value) {
  std::string config = ReadBytes(kRobotConfig);
  const auto set = [&](const std::string& from, const std::string& to) {
    const auto at = config.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) config.replace(at, from.size(), to);
  };
  set(line, value);
  set("settings = \"../maps/campus/site.toml\"",
      "settings = \"" + std::string(AUTOPILOT_SOURCE_DIR) + "/maps/campus/site.toml\"");
  const std::string path = Temp(name);
  std::ofstream(path) << config;
  return path;
}

std::vector<driver_stats_t> CameraStats(const std::string& log_path) {
  std::vector<driver_stats_t> out;
  lcm::LogFile f(log_path, "r");
  EXPECT_TRUE(f.good()) << log_path;
  while (const lcm::LogEvent* e = f.readNextEvent()) {
    if (e->channel != "CAMERA_STATS") continue;
    out.emplace_back();
    EXPECT_GT(out.back().decode(e->data, 0, e->datalen), 0);
  }
  return out;
}

// `autopilot run` with a recorded folder as the camera (the bench): the camera task plays it on
// the robot's clock and publishes its frames at camera.depth_rate_hz; CAMERA_STATS says so.
TEST(AutopilotCameraTest, RunPlaysARecordedFolderAsTheCamera) {
  const std::string dir = Temp("recorded_camera");
  std::filesystem::create_directories(dir);
  std::ofstream index(dir + "/frames.csv");
  index << "# time_s,colour,depth\n";
  for (int k = 0; k < 15; ++k) {  // 0.5 s at 30 Hz: a flat floor 1.5 m away, and grey
    const std::string d = "depth_" + std::to_string(k) + ".png";
    const std::string c = "colour_" + std::to_string(k) + ".png";
    ASSERT_TRUE(cv::imwrite(dir + "/" + d, cv::Mat(480, 640, CV_16UC1, cv::Scalar(1500 + k))));
    ASSERT_TRUE(cv::imwrite(dir + "/" + c, cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90))));
    index << k / 30.0 << "," << c << "," << d << "\n";
  }
  index.close();
  const std::string config =
      RobotConfigWithCamera("robot_folder_camera.toml", "source = \"astra\"",
                            "source = \"folder\"\nfolder = \"" + dir + "\"\nfolder_loop = true");
  const std::string log_path = Temp("folder_camera.lcm");
  const auto r = RunProgram(
      {kBin, "run", "--config", config, "--duration", "2.5", "--log", log_path, "--lcm-url", ""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<driver_stats_t> stats = CameraStats(log_path);
  ASSERT_GE(stats.size(), 2u);
  const driver_stats_t& last = stats.back();
  EXPECT_EQ(last.driver, "camera");
  EXPECT_EQ(last.source, "folder " + dir);
  EXPECT_EQ(last.state, "open");
  EXPECT_EQ(last.bad_checksum, 0);
  EXPECT_EQ(last.resyncs, 0);  // every frame had its colour
  // ~2 s between the first and the last stats at 10 Hz (robot.toml's depth_rate_hz).
  EXPECT_GE(last.packets, 12);
  EXPECT_LE(last.packets, 30);
  EXPECT_EQ(last.bytes, last.packets * (160 * 120 * 4 + 160 * 120 * 3));
  const Log log = ReadLog(log_path);
  ASSERT_FALSE(log.stats.empty());
  EXPECT_NE(FindTask(log.stats.back(), "camera_driver"), nullptr);
}

// The Astra unplugged: `run` starts anyway, says why, and the camera stays "reopening".
TEST(AutopilotCameraTest, RunWithoutTheAstraSaysSoAndKeepsTrying) {
  const std::string config =
      RobotConfigWithCamera("robot_missing_camera.toml", "colour_device = \"/dev/video0\"",
                            "colour_device = \"/dev/video_autopilot_missing\"");
  const std::string log_path = Temp("missing_camera.lcm");
  const auto r = RunProgram(
      {kBin, "run", "--config", config, "--duration", "1.5", "--log", log_path, "--lcm-url", ""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("camera openni2 any device: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(retrying)"), std::string::npos) << r.err;
  const std::vector<driver_stats_t> stats = CameraStats(log_path);
  ASSERT_FALSE(stats.empty());
  EXPECT_EQ(stats.back().state, "reopening");
  EXPECT_EQ(stats.back().packets, 0);
  EXPECT_EQ(stats.back().source, "openni2 any device + v4l2 /dev/video_autopilot_missing 640x480");
}

}  // namespace
}  // namespace autopilot
