#include "task_table.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

namespace autopilot::app {

using namespace autopilot::config;

using core::PeriodFromRateUs;

const std::vector<TaskRow>& TaskTable() {
  // Within one instant of the virtual clock, higher priorities run first: the simulated devices,
  // then safety, the link (telemetry in, command out), the gate, the other drivers, telemetry.
  static const std::vector<TaskRow> table = {
      {.spec = {kSimDevicesTask, PeriodFromRateUs(100.0), "", 5'000, 90, -1},
       .when = {.sim_only = true, .live_only = true},
       .inputs = {kLidarTx, kLinkTx},
       .outputs = {kLidarRx, kGnssRx, kLinkRx, kSimTruth, "DEPTH_IMAGE?"},
       .what = "world, vehicle, X4, NEO-M8N, Mega (and the Astra's frames) on the wire"},
      {.spec = {kSafetyTask, PeriodFromRateUs(100.0), "", 500, 88, -1},
       .when = {},
       .inputs = {kMegaState, kDriveCommand, "GNSS_FIX?", "POSE_ESTIMATE?", kEstopReceived,
                  kOperatorCommandReceived},
       .outputs = {kSafetyStatus},
       .what = "ages and validity of safety.required, firmware, EKF, battery -> drive verdict"},
      {.spec = {kLinkTask, PeriodFromRateUs(100.0), "", 1'000, 85, -1},
       .when = {.live_only = true},
       .inputs = {"LINK_RX?", kDriveCommand, kSafetyStatus},
       .outputs = {kImu, kMegaState, kLinkStats, "LINK_TX?"},
       .what = "the Mega's link: telemetry in, drive commands and latch clears out"},
      {.spec = {kDriveGateTask, PeriodFromRateUs(50.0), "", 1'000, 80, -1},
       .when = {},
       // Either may be absent (no mission on the robot, replay): the gate then drives zero.
       .inputs = {"CONTROL_COMMAND?", "SAFETY_STATUS?"},
       .outputs = {kDriveCommand},
       .what = "the controller's request clamped to the supervisor's verdict; zero without"},
      {.spec = {kLidarTask, PeriodFromRateUs(100.0), "", 2'000, 70, -1},
       .when = {.live_only = true},
       .inputs = {"LIDAR_RX?"},
       .outputs = {kScan, kLidarStats, "LIDAR_TX?"},
       .what = "YDLIDAR X4 bytes -> scans (7 Hz revolutions)"},
      {.spec = {kGnssTask, PeriodFromRateUs(100.0), "", 1'000, 60, -1},
       .when = {.live_only = true},
       .inputs = {"GNSS_RX?"},
       .outputs = {kGnssFix, kGnssStats},
       .what = "NMEA bytes -> fixes (lat/lon and site ENU)"},
      // The robot's RGB-D camera (any camera option; the simulator renders its own frames).
      {.spec = {kCameraTask, PeriodFromRateUs(100.0), "", 5'000, 39, -1},
       .when = {.live_only = true, .configured = true},
       .inputs = {},
       .outputs = {kDepthImage, kCameraStats},
       .what = "the Astra (V4L2 colour + OpenNI2 depth) or a recorded folder -> RGB-D frames"},
      // Estimation: the EKF runs on each IMU sample (100 Hz), lidar odometry on each scan.
      {.spec = {kEkfTask, 0, kImu, 2'000, 75, -1},
       .when = {},
       .inputs = {kImu, kGnssFix, kMegaState, "LIDAR_ODOMETRY?", "MAP_MATCH?", "ROAD_MATCH?",
                  "VISUAL_ODOMETRY?", "INITIAL_POSE?"},
       .outputs = {kPoseEstimate},
       .what = "EKF (MRPT): map- and odom-frame pose, late measurements at their sample time"},
      {.spec = {kLidarOdometryTask, 0, kScan, 60'000, 40, -1},
       .when = {},
       .inputs = {kScan, kPoseEstimate},
       .outputs = {kLidarOdometry},
       .what = "deskewed ICP to keyscans (MRPT), degeneracy check, covariance"},
      // The scan against the map's walls, every estimation.map_match_interval_s: its own row,
      // since a 12 m window (an unsure prior) takes 45-135 ms.
      {.spec = {kMapMatchingTask, 0, kScan, 150'000, 36, -1},
       .when = {.configured = true},
       .inputs = {kScan, kPoseEstimate},
       .outputs = {kMapMatch},
       .what = "correlative match to the OSM walls (distance field), covariance from the score"},
      // RGB-D visual odometry on each camera frame (camera.visual_odometry only).
      {.spec = {kVisualOdometryTask, 0, kDepthImage, 60'000, 38, -1},
       .when = {.live_only = true, .configured = true},
       .inputs = {kDepthImage},
       .outputs = {kVisualOdometry},
       .what = "ORB + depth, SQPnP RANSAC -> relative poses"},
      // ENet on the colour frames (camera.road_edges, road_obstacles): the road's edges matched
      // to the map, the not-road boundary for the costmap.
      {.spec = {kSegmentationTask, 0, kDepthImage, 80'000, 37, -1},
       .when = {.live_only = true, .configured = true},
       .inputs = {kDepthImage, kPoseEstimate},
       .outputs = {kRoadSegmentation, kRoadMask, "ROAD_MATCH?", "ROAD_BOUNDARY?"},
       .what = "ENet road mask, frame readable or not -> road edges matched to the map; the not-road boundary"},
      // Navigation (with a mission only): costmap and local plan at 10 Hz, the path follower at
      // 50 Hz publishing CONTROL_COMMAND, the mission (router, state machine) at 10 Hz.
      {.spec = {kCostmapTask, PeriodFromRateUs(10.0), "", 30'000, 35, -1},
       .when = {.mission = true},
       .inputs = {kScan, kMegaState, kPoseEstimate, "DEPTH_IMAGE?", "ROAD_BOUNDARY?"},
       .outputs = {kCostmap},
       .what = "OctoMap rolling costmap in the odom frame: scan, IR, camera layers"},
      {.spec = {kLocalPlannerTask, PeriodFromRateUs(10.0), "", 50'000, 30, -1},
       .when = {.mission = true},
       .inputs = {kRoute, kPoseEstimate, kCostmap},
       .outputs = {kLocalPath},
       .what = "sliding waypoints, OMPL Dubins fallback; touching retry"},
      {.spec = {kPathControllerTask, PeriodFromRateUs(50.0), "", 2'000, 65, -1},
       .when = {.mission = true},
       .inputs = {kLocalPath, kPoseEstimate, kCostmap, kScan, kMegaState, kSafetyStatus},
       .outputs = {kControlCommand},
       .what = "pure pursuit, swept-arc check, IR guard, backups, heading alignment"},
      {.spec = {kMissionTask, PeriodFromRateUs(10.0), "", 20'000, 20, -1},
       .when = {.mission = true},
       .inputs = {kPoseEstimate, kSafetyStatus, "GNSS_FIX?", "SIM_TRUTH?"},
       .outputs = {kRoute, kMissionState, kInitialPose},
       .what = "goal, A* router over OSM, mission state machine, failsafe, return to start"},
      {.spec = {kSimScriptTask, PeriodFromRateUs(50.0), "", 200, 50, -1},
       .when = {.sim_only = true, .live_only = true},
       .inputs = {},
       .outputs = {kControlCommand},
       .what = "sim without a mission: sim.script's segments as drive requests"},
      // The fleet link ([fleet]): VDA 5050 over MQTT, the network on the link's own thread.
      {.spec = {kFleetTask, PeriodFromRateUs(10.0), "", 5'000, 12, -1},
       .when = {.configured = true},
       .inputs = {"POSE_ESTIMATE?", "MISSION_STATE?", "SAFETY_STATUS?", "MEGA_STATE?"},
       .outputs = {"ESTOP_RECEIVED?", "OPERATOR_COMMAND_RECEIVED?"},
       .what = "VDA 5050 over MQTT: orders -> signed goals, instant actions; state, connection"},
      {.spec = {kTelemetryTask, PeriodFromRateUs(10.0), "", 20'000, 10, -1},
       .when = {},
       .inputs = {},
       .outputs = {"RUNTIME_STATS"},
       .what = "every logged channel -> LCM and the log; RUNTIME_STATS at 1 Hz"},
  };
  return table;
}

std::vector<core::TaskSpec> TaskSpecs() {
  std::vector<core::TaskSpec> out;
  for (const auto& row : TaskTable()) out.push_back(row.spec);
  return out;
}

const TaskRow& ReplayRow() {
  // First in each instant: the log's operator input is there before the supervisor reads it.
  static const TaskRow row = {
      .spec = {kReplayTask, PeriodFromRateUs(1000.0), "", 1'000, 95, -1},
      .when = {},
      .inputs = {},
      .outputs = {},
      .what = "reads the log ahead; forwards what nothing recomputes; operator input; the end"};
  return row;
}

TaskRow StandInRow(const TaskRow& row) {
  TaskRow s = row;
  if (!s.spec.periodic()) {
    s.spec.period_us = PeriodFromRateUs(1000.0);
    s.spec.trigger_channel.clear();
  }
  s.inputs.clear();
  s.what = "replayed: the log's " + (s.outputs.empty() ? std::string("-") : s.outputs.front());
  for (std::size_t i = 1; i < s.outputs.size(); ++i) s.what += ", " + s.outputs[i];
  return s;
}

const std::vector<std::string>& ExternalChannels() {
  static const std::vector<std::string> external = {kRunInfo, kEstopReceived,
                                                    kOperatorCommandReceived};
  return external;
}

std::string ChannelName(const std::string& entry) {
  return !entry.empty() && entry.back() == '?' ? entry.substr(0, entry.size() - 1) : entry;
}

core::Status CheckWiring(const std::vector<TaskRow>& rows,
                         const std::vector<std::string>& external) {
  std::map<std::string, std::string> writer;  // channel -> the row writing it
  for (const TaskRow& row : rows) {
    for (const std::string& o : row.outputs) {
      const std::string c = ChannelName(o);
      const auto [it, fresh] = writer.emplace(c, row.spec.name);
      if (!fresh) {
        return core::InvalidArgumentError("task table: channel " + c + " has two writers: " +
                                          it->second + " and " + row.spec.name);
      }
    }
  }
  for (const TaskRow& row : rows) {
    for (const std::string& in : row.inputs) {
      if (in.empty() || in.back() == '?') continue;
      if (writer.count(in) != 0) continue;
      if (std::find(external.begin(), external.end(), in) != external.end()) continue;
      return core::InvalidArgumentError("task table: " + row.spec.name + " reads " + in +
                                        ", which no task of this run publishes");
    }
  }
  return core::Status::Ok();
}

std::string FormatTaskTable(const std::vector<TaskRow>& rows) {
  const auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
    return s.empty() ? std::string("-") : s;
  };
  std::string out;
  char line[256];
  std::snprintf(line, sizeof(line), "%-18s %-20s %9s %4s %4s  %s\n", "task", "rate / trigger",
                "budget", "prio", "cpu", "inputs -> outputs");
  out += line;
  for (const TaskRow& row : rows) {
    const core::TaskSpec& t = row.spec;
    char rate[64];
    if (t.periodic()) {
      std::snprintf(rate, sizeof(rate), "%g Hz", 1e6 / static_cast<double>(t.period_us));
    } else {
      std::snprintf(rate, sizeof(rate), "each %s", t.trigger_channel.c_str());
    }
    char budget[32];
    std::snprintf(budget, sizeof(budget), "%g ms", static_cast<double>(t.budget_us) / 1e3);
    char cpu[16];
    std::snprintf(cpu, sizeof(cpu), "%s", t.cpu < 0 ? "any" : std::to_string(t.cpu).c_str());
    std::snprintf(line, sizeof(line), "%-18s %-20s %9s %4d %4s  ", t.name.c_str(), rate, budget,
                  t.priority, cpu);
    out += line;
    out += join(row.inputs) + " -> " + join(row.outputs) + "\n";
    out += std::string(19, ' ') + row.what + "\n";
  }
  return out;
}

}  // namespace autopilot::app
