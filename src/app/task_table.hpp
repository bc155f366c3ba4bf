#pragma once
// The robot in two tables: every task (rate or trigger, budget, priority, CPU) and every
// channel (type, nominal rate, logged). Reading these is reading the robot.

#include <string>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/task.hpp"

namespace autopilot::app {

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
inline constexpr const char* kVisualOdometry = "VISUAL_ODOMETRY";
inline constexpr const char* kRoadMatch = "ROAD_MATCH";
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

// Where a row runs, as named flags; all false: in every mode, always.
struct RunsWhen {
  bool sim_only = false;    // only in `autopilot sim` (and, as stand-ins, a replay of its log)
  bool live_only = false;   // not run in replay: it needs the devices (or their simulation, or
                            // camera frames, which are not logged); replay plays its logged
                            // outputs instead, through a stand-in with its rate and priority
  bool mission = false;     // only with a mission (--goal, --campaign, --goals-from-lcm)
  bool configured = false;  // only when its option is on (map matching; the camera rows:
                            // depth, visual_odometry, road_edges)
};

// One row of the robot: its task (rate or trigger, budget, priority, CPU), where it runs, the
// channels it reads and writes ("NAME?": read when present, e.g. a camera layer), and what it
// does, in one line. Start-up checks the rows that run (CheckWiring).
struct TaskRow {
  core::TaskSpec spec;
  RunsWhen when;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::string what;
};
const std::vector<TaskRow>& TaskTable();
std::vector<core::TaskSpec> TaskSpecs();  // all rows, for the config's [tasks.*]
// The extra row of `autopilot replay`: reads the log in 1 ms steps of the virtual clock.
const TaskRow& ReplayRow();
// A live_only row's stand-in in replay: its name, priority and rate (a trigger: every 1 ms),
// no inputs, the same outputs, delivered from the log.
TaskRow StandInRow(const TaskRow& row);
// Channels published outside any task: RUN_INFO at start-up, the operator's e-stop and commands
// (the LCM listener's thread).
const std::vector<std::string>& ExternalChannels();

// The rows that run, checked as wiring: every input a row requires has a publisher among them
// (or is external), and no channel has two writers. InvalidArgument naming the first fault.
core::Status CheckWiring(const std::vector<TaskRow>& rows,
                         const std::vector<std::string>& external);

// `autopilot tasks`: the rows as a table (name, rate or trigger, budget, priority, CPU,
// inputs -> outputs).
std::string FormatTaskTable(const std::vector<TaskRow>& rows);
// A row's input or output without its "?" (optional) mark: the channel's name.
std::string ChannelName(const std::string& entry);
// Channels the app registers (RUNTIME_STATS is the telemetry task's own).
const std::vector<core::ChannelSpec>& ChannelTable();
const core::ChannelSpec& ChannelSpecOf(const char* name);

}  // namespace autopilot::app
