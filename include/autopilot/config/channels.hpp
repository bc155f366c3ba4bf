#pragma once
// The robot's channels (name, payload type, nominal rate, logged) and its tasks' names: what the
// nodes of every module register and look up, and what the task table wires.

#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"

namespace autopilot::config {

inline constexpr const char* kControlCommand = "CONTROL_COMMAND";
inline constexpr const char* kSafetyStatus = "SAFETY_STATUS";
inline constexpr const char* kDriveCommand = "DRIVE_COMMAND";
inline constexpr const char* kRunInfo = "RUN_INFO";
inline constexpr const char* kScan = "SCAN";
inline constexpr const char* kGnssFix = "GNSS_FIX";
inline constexpr const char* kImu = "IMU";
inline constexpr const char* kMegaState = "MEGA_STATE";
inline constexpr const char* kLidarStats = "LIDAR_STATS";
inline constexpr const char* kGnssStats = "GNSS_STATS";
inline constexpr const char* kLinkStats = "LINK_STATS";
inline constexpr const char* kCameraStats = "CAMERA_STATS";
inline constexpr const char* kSimTruth = "SIM_TRUTH";
inline constexpr const char* kPoseEstimate = "POSE_ESTIMATE";
inline constexpr const char* kLidarOdometry = "LIDAR_ODOMETRY";
inline constexpr const char* kMapMatch = "MAP_MATCH";
inline constexpr const char* kDepthImage = "DEPTH_IMAGE";
inline constexpr const char* kRoadBoundary = "ROAD_BOUNDARY";
inline constexpr const char* kRoadMask = "ROAD_MASK";
inline constexpr const char* kVisualOdometry = "VISUAL_ODOMETRY";
inline constexpr const char* kRoadMatch = "ROAD_MATCH";
inline constexpr const char* kRoadSegmentation = "ROAD_SEGMENTATION";
inline constexpr const char* kCostmap = "COSTMAP";
inline constexpr const char* kRoute = "ROUTE";
inline constexpr const char* kLocalPath = "LOCAL_PATH";
inline constexpr const char* kMissionState = "MISSION_STATE";
inline constexpr const char* kInitialPose = "INITIAL_POSE";
// The operator's e-stop and commands: the LCM channels the robot listens on, and the channels of
// what it received (logged under their own names, so the robot never hears its own log echo).
inline constexpr const char* kEstop = "ESTOP";
inline constexpr const char* kOperatorCommand = "OPERATOR_COMMAND";
inline constexpr const char* kEstopReceived = "ESTOP_RECEIVED";
inline constexpr const char* kOperatorCommandReceived = "OPERATOR_COMMAND_RECEIVED";
// Bytes between the simulated devices and the drivers (sim only, not logged).
inline constexpr const char* kLidarRx = "LIDAR_RX";
inline constexpr const char* kLidarTx = "LIDAR_TX";
inline constexpr const char* kGnssRx = "GNSS_RX";
inline constexpr const char* kGnssTx = "GNSS_TX";
inline constexpr const char* kLinkRx = "LINK_RX";
inline constexpr const char* kLinkTx = "LINK_TX";

// Task names, as the table and the config's [tasks.*] use them.
inline constexpr const char* kSimDevicesTask = "sim_devices";
inline constexpr const char* kSafetyTask = "safety_supervisor";
inline constexpr const char* kLinkTask = "mega_link";
inline constexpr const char* kDriveGateTask = "drive_gate";
inline constexpr const char* kLidarTask = "lidar_driver";
inline constexpr const char* kGnssTask = "gnss_driver";
inline constexpr const char* kCameraTask = "camera_driver";
inline constexpr const char* kSimScriptTask = "sim_script";
inline constexpr const char* kTelemetryTask = "telemetry";
inline constexpr const char* kFleetTask = "fleet";
inline constexpr const char* kLidarOdometryTask = "lidar_odometry";
inline constexpr const char* kMapMatchingTask = "map_matching";
inline constexpr const char* kVisualOdometryTask = "visual_odometry";
inline constexpr const char* kSegmentationTask = "segmentation";
inline constexpr const char* kEkfTask = "ekf";
inline constexpr const char* kReplayTask = "replay_source";
inline constexpr const char* kCostmapTask = "costmap";
inline constexpr const char* kLocalPlannerTask = "local_planner";
inline constexpr const char* kPathControllerTask = "path_controller";
inline constexpr const char* kMissionTask = "mission";

// Every channel the nodes register (RUNTIME_STATS is the telemetry task's own).
const std::vector<core::ChannelSpec>& ChannelTable();
// The row of `name`; a name missing from the table is a wiring bug and aborts.
const core::ChannelSpec& ChannelSpecOf(const char* name);

// Registers the LCM-typed channel `name` of the table, logged with its LCM encoding.
template <class T>
core::LatestChannel<T>* Logged(core::ChannelRegistry* reg, const char* name) {
  return &reg->AddLatest<T>(ChannelSpecOf(name), telemetry::LcmEncoder<T>());
}

}  // namespace autopilot::config
