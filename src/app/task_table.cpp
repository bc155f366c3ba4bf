#include "task_table.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>

namespace autopilot::app {

using core::PeriodFromRateUs;

const std::vector<TaskRow>& TaskTable() {
  // Within one instant of the virtual clock, higher priorities run first: the simulated devices,
  // then safety, the link (telemetry in, command out), the gate, the other drivers, telemetry.
  // Later capabilities add their rows (estimation, mapping, planning, control; ARCHITECTURE.md).
  static const std::vector<TaskRow> table = {
      //  name               period_us               trig budget_us prio cpu   sim_only device
      {{kSimDevicesTask, PeriodFromRateUs(100.0), "", 5'000, 90, -1}, true, true},
      {{kSafetyTask, PeriodFromRateUs(100.0), "", 500, 88, -1}, false, true},
      {{kLinkTask, PeriodFromRateUs(100.0), "", 1'000, 85, -1}, false, true},
      {{kDriveGateTask, PeriodFromRateUs(50.0), "", 1'000, 80, -1}, false, false},
      {{kLidarTask, PeriodFromRateUs(100.0), "", 2'000, 70, -1}, false, true},
      {{kGnssTask, PeriodFromRateUs(100.0), "", 1'000, 60, -1}, false, true},
      // The robot's RGB-D camera (any camera option; the simulator renders its own frames).
      {{kCameraTask, PeriodFromRateUs(100.0), "", 5'000, 39, -1}, false, true, false, true},
      // Estimation: the EKF runs on each IMU sample (100 Hz), lidar odometry on each scan.
      {{kEkfTask, 0, kImu, 2'000, 75, -1}, false, false},
      {{kLidarOdometryTask, 0, kScan, 60'000, 40, -1}, false, false},
      // RGB-D visual odometry on each camera frame (camera.visual_odometry only).
      {{kVisualOdometryTask, 0, kDepthImage, 60'000, 38, -1}, false, false, false, true},
      // ENet on the colour frames (camera.road_edges, road_obstacles): the road's edges matched
      // to the map, the not-road boundary for the costmap.
      {{kSegmentationTask, 0, kDepthImage, 80'000, 37, -1}, false, false, false, true},
      // Navigation (with a mission only): costmap and local plan at 10 Hz, the path follower at
      // 50 Hz publishing CONTROL_COMMAND, the mission (router, state machine) at 10 Hz.
      {{kCostmapTask, PeriodFromRateUs(10.0), "", 30'000, 35, -1}, false, false, true},
      {{kLocalPlannerTask, PeriodFromRateUs(10.0), "", 50'000, 30, -1}, false, false, true},
      {{kPathControllerTask, PeriodFromRateUs(50.0), "", 2'000, 65, -1}, false, false, true},
      {{kMissionTask, PeriodFromRateUs(10.0), "", 20'000, 20, -1}, false, false, true},
      {{kSimScriptTask, PeriodFromRateUs(50.0), "", 200, 50, -1}, true, false},
      {{kTelemetryTask, PeriodFromRateUs(10.0), "", 20'000, 10, -1}, false, false},
  };
  return table;
}

std::vector<core::TaskSpec> TaskSpecs() {
  std::vector<core::TaskSpec> out;
  for (const auto& row : TaskTable()) out.push_back(row.spec);
  return out;
}

const core::TaskSpec& ReplayTask() {
  static const core::TaskSpec row = {kReplayTask, PeriodFromRateUs(1000.0), "", 1'000, 0, -1};
  return row;
}

const std::vector<core::ChannelSpec>& ChannelTable() {
  static const std::vector<core::ChannelSpec> table = {
      //  name            type                          rate_hz  logged
      {kRunInfo, "autopilot.run_info_t", 0.0, true},
      {kControlCommand, "autopilot.drive_command_t", 50.0, true},
      {kSafetyStatus, "autopilot.safety_status_t", 100.0, true},
      {kDriveCommand, "autopilot.drive_command_t", 50.0, true},
      {kScan, "autopilot.scan_t", 7.0, true},
      {kGnssFix, "autopilot.gnss_fix_t", 5.0, true},
      {kImu, "autopilot.imu_t", 100.0, true},
      {kMegaState, "autopilot.mega_state_t", 100.0, true},
      {kLidarStats, "autopilot.driver_stats_t", 1.0, true},
      {kGnssStats, "autopilot.driver_stats_t", 1.0, true},
      {kLinkStats, "autopilot.driver_stats_t", 1.0, true},
      {kCameraStats, "autopilot.driver_stats_t", 1.0, true},
      {kSimTruth, "autopilot.sim_truth_t", 10.0, true},
      {kPoseEstimate, "autopilot.pose_estimate_t", 100.0, true},
      {kLidarOdometry, "autopilot.lidar_odometry_t", 7.0, true},
      {kMapMatch, "autopilot.map_match_t", 2.0, true},
      {kVisualOdometry, "autopilot.lidar_odometry_t", 10.0, true},
      {kRoadMatch, "autopilot.map_match_t", 2.0, true},
      {kCostmap, "autopilot.costmap_t", 10.0, true},
      {kEstopReceived, "autopilot.estop_t", 0.0, true},
      {kOperatorCommandReceived, "autopilot.operator_command_t", 0.0, true},
      {kDepthImage, "app.DepthFrame", 10.0, false},
      {kRoadBoundary, "app.RoadBoundary", 2.0, false},
      {kLidarRx, "app.ByteChunk", 0.0, false},
      {kLidarTx, "app.ByteChunk", 0.0, false},
      {kGnssRx, "app.ByteChunk", 0.0, false},
      {kGnssTx, "app.ByteChunk", 0.0, false},
      {kLinkRx, "app.ByteChunk", 0.0, false},
      {kLinkTx, "app.ByteChunk", 0.0, false},
  };
  return table;
}

const core::ChannelSpec& ChannelSpecOf(const char* name) {
  for (const auto& s : ChannelTable()) {
    if (s.name == name) return s;
  }
  std::fprintf(stderr, "fatal: channel %s missing from the channel table\n", name);
  std::abort();
}

}  // namespace autopilot::app
