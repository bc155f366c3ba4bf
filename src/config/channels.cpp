#include "autopilot/config/channels.hpp"

#include <cstdio>
#include <cstdlib>

namespace autopilot::config {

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
      {kRoadSegmentation, "autopilot.road_segmentation_t", 1.0, true},
      {kCostmap, "autopilot.costmap_t", 10.0, true},
      {kRoute, "autopilot.route_t", 0.0, true},
      {kLocalPath, "autopilot.local_path_t", 10.0, true},
      {kMissionState, "autopilot.mission_state_t", 10.0, true},
      {kInitialPose, "autopilot.initial_pose_t", 0.0, true},
      {kEstopReceived, "autopilot.estop_t", 0.0, true},
      {kOperatorCommandReceived, "autopilot.operator_command_t", 0.0, true},
      {kDepthImage, "perception.DepthFrame", 10.0, false},
      {kRoadBoundary, "perception.RoadBoundary", 2.0, false},
      {kRoadMask, "perception.RoadMask", 2.0, false},
      {kLidarRx, "drivers.ByteChunk", 0.0, false},
      {kLidarTx, "drivers.ByteChunk", 0.0, false},
      {kGnssRx, "drivers.ByteChunk", 0.0, false},
      {kGnssTx, "drivers.ByteChunk", 0.0, false},
      {kLinkRx, "drivers.ByteChunk", 0.0, false},
      {kLinkTx, "drivers.ByteChunk", 0.0, false},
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

}  // namespace autopilot::config
