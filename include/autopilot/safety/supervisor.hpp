#pragma once
// The host safety supervisor: from every input's health, the firmware's state, GNSS, EKF,
// battery, motion, task liveness, the e-stop and the config, it decides at each step whether the
// robot may drive, how fast, which failsafe action applies, and why (readable reasons), and runs
// the pre-arm readiness checks (ArduPilot style) that gate arming.
// Units: SI with the unit in the name (s, m, m/s, V); times are process-clock microseconds.
// Thread-safety: one owner (the supervisor task); pure: no threads, no clock, no I/O.
// Edges: a fault must be present for its policy's raise_after_s before its action engages and
// absent for clear_after_s before it disengages (brief glitches do not flip the action); a STOP
// engaged while armed latches until its cause is gone and the operator resumes (within
// resume_valid_s of the resume); WAIT resumes by itself. Missing data: an EKF that never reported
// is not converged, a GNSS fix never seen is "no fix" since the first step, an unknown (NaN)
// battery voltage or measured speed skips those checks (link loss covers the silence). A step
// whose time goes backwards is counted and evaluated at the last time seen.

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/safety/input_check.hpp"

namespace autopilot::safety {

// Failsafe actions, least to most restrictive (the most restrictive active one wins).
enum class Action : std::uint8_t {
  kNone = 0,       // drive normally; as a policy: the check is disabled (readiness too)
  kCreep,          // drive with speed_limit_mps = creep_speed_mps
  kReturnToStart,  // a request to the mission layer to head back; driving stays allowed
  kWait,           // stop; resume by itself once the fault has cleared
  kStop,           // stop; latched until the fault has cleared and the operator resumes
};
const char* ActionName(Action action);  // "NONE", "CREEP", "RETURN_TO_START", "WAIT", "STOP"

// The faults the supervisor knows, in the order their reasons are listed within one action.
enum class Fault : std::uint8_t {
  kEstop = 0,        // operator e-stop engaged
  kConfigInvalid,    // the configuration did not validate
  kTaskStopped,      // a task of the runner stopped running (hung or stalled loop)
  kBumpIr,           // firmware latched a stop on bump or IR proximity
  kFirmwareFault,    // firmware reports an IMU or servo fault
  kFirmwareVersion,  // no Hello yet, protocol mismatch, or firmware older than required
  kBatteryCritical,  // main pack below battery_critical_v
  kLinkLoss,         // link channel silent/invalid, or the firmware in FAILSAFE
  kStuck,            // commanded motion but no movement
  kLidarLoss,        // lidar channel silent/invalid
  kInputLoss,        // another required input silent/invalid
  kEkfUnhealthy,     // EKF not converged or position std too large
  kEkfNoHeading,     // EKF has its position but no heading yet (it needs motion to learn it)
  kCameraLoss,       // camera channel silent/invalid
  kGnssLoss,         // no usable GNSS fix
  kBatteryLow,       // main pack below battery_low_v
  kPaused,           // an operator's (the fleet's) pause: held until unpaused
  kCount,
};
constexpr std::size_t kNumFaults = static_cast<std::size_t>(Fault::kCount);
const char* FaultName(Fault fault);  // "ESTOP", "GNSS_LOSS", ...

// What one fault does, and the hysteresis on it.
struct FaultPolicy {
  Action action = Action::kStop;
  double raise_after_s = 0.0;  // present continuously this long before the action engages, [0, 600]
  double clear_after_s = 0.0;  // absent continuously this long before it disengages, [0, 600]
};

struct SupervisorOptions {
  // Staleness of the channel healths (stale_after_periods); `required` is not used here: the
  // supervisor checks every health it is given.
  InputCheckOptions inputs;
  // Channel names whose loss is its own fault; any other failing input is kInputLoss.
  std::string lidar_channel = "SCAN";
  std::string camera_channel = "CAMERA";
  std::string gnss_channel = "GNSS_FIX";
  std::string link_channel = "MEGA_STATE";

  double max_speed_mps = 1.5;    // speed limit without a restricting fault, (0, 10]
  double creep_speed_mps = 0.3;  // speed limit under CREEP, (0, max_speed_mps]

  int gnss_min_sats = 5;       // fewer satellites = no usable fix, [0, 64]
  double gnss_max_hdop = 3.0;  // larger HDOP = no usable fix (not reported = not checked), > 0
  double ekf_max_position_std_m = 1.0;  // larger = EKF unhealthy, > 0

  double battery_low_v = 21.6;       // 6S at 3.6 V per cell, > battery_critical_v
  double battery_critical_v = 21.0;  // 6S at 3.5 V per cell, > 0

  double stuck_min_command_mps = 0.2;  // |commanded| at least this counts as commanded motion, > 0
  double stuck_max_speed_mps = 0.05;   // |measured| below this counts as not moving, >= 0
  // (how long: stuck.raise_after_s)

  int expected_protocol_version = 1;  // link::kProtocolVersion the host speaks, [0, 255]
  int min_firmware_major = 0;         // oldest firmware accepted, [0, 255] each
  int min_firmware_minor = 1;
  int min_firmware_patch = 0;

  double resume_valid_s = 5.0;  // a resume releases STOP latches that clear within this, (0, 600]
  // Arm by itself whenever ready (simulation, bench); the robot arms on an operator command.
  bool auto_arm = false;

  FaultPolicy estop{Action::kStop, 0.0, 0.0};
  FaultPolicy config_invalid{Action::kStop, 0.0, 0.0};
  FaultPolicy task_stopped{Action::kStop, 0.0, 1.0};
  FaultPolicy bump_ir{Action::kStop, 0.0, 0.2};
  FaultPolicy firmware_fault{Action::kStop, 0.1, 1.0};
  FaultPolicy firmware_version{Action::kStop, 0.0, 0.0};
  FaultPolicy battery_critical{Action::kStop, 2.0, 10.0};  // rides through load sag
  FaultPolicy link_loss{Action::kWait, 0.0, 1.0};
  FaultPolicy stuck{Action::kStop, 3.0, 1.0};  // raise_after_s = how long stuck
  FaultPolicy lidar_loss{Action::kWait, 0.0, 1.0};
  FaultPolicy input_loss{Action::kWait, 0.0, 0.5};
  FaultPolicy ekf_unhealthy{Action::kWait, 0.5, 2.0};
  // Not a readiness check: the GNSS course gives the heading only once the robot moves, slowly.
  FaultPolicy ekf_no_heading{Action::kCreep, 0.0, 0.5};
  FaultPolicy camera_loss{Action::kCreep, 0.5, 2.0};
  FaultPolicy gnss_loss{Action::kCreep, 2.0, 5.0};
  FaultPolicy battery_low{Action::kReturnToStart, 5.0, 30.0};
  FaultPolicy paused{Action::kWait, 0.0, 0.0};

  const FaultPolicy& PolicyFor(Fault fault) const;
  core::Status Validate() const;
};

// The Mega's report (link::Hello and link::Telemetry, firmware/link_protocol.h).
struct FirmwareStatus {
  bool hello_received = false;  // a Hello since the link (re)started
  int protocol_version = -1;    // Hello.protocol_version
  int version_major = 0;        // Hello.firmware_major/minor/patch
  int version_minor = 0;
  int version_patch = 0;
  int state = -1;  // Telemetry.state (link::FirmwareState); -1 = no telemetry yet
  int faults = 0;  // Telemetry.faults (link::FaultBit bits)
};

struct GnssStatus {
  int fix_quality = 0;  // GGA quality: 0 none, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, 6 DR
  int sats_used = 0;
  double hdop = -1.0;  // < 0 = not reported
};

// The state estimator's health (POSE_ESTIMATE); the defaults mean "not converged".
struct EkfStatus {
  bool converged = false;
  double position_std_m = std::numeric_limits<double>::quiet_NaN();  // NaN = unknown
  std::string reason;  // why not converged, from the estimator ("no heading yet: ...")
  // Position known, heading not yet (no trusted magnetometer): CREEP instead of WAIT.
  bool heading_only = false;
};

// Authenticated operator requests that reached this step (see operator_commands.hpp).
struct OperatorRequests {
  bool arm = false;     // refused with the first readiness reason unless ready
  bool disarm = false;  // always honoured
  bool resume = false;  // acknowledges STOP latches (released once their faults clear)
  bool pause = false;   // holds the robot (PAUSED, WAIT) until unpause; the goal is kept
  bool unpause = false;
};

struct SupervisorInputs {
  core::TimeUs now_us = 0;
  std::vector<InputHealth> inputs;  // every required channel (GatherInputs)
  FirmwareStatus firmware;
  GnssStatus gnss;
  EkfStatus ekf;
  double battery_main_v = std::numeric_limits<double>::quiet_NaN();  // NaN = unknown
  double commanded_speed_mps = 0.0;  // what the drive gate passes to the motor
  double measured_speed_mps = std::numeric_limits<double>::quiet_NaN();  // NaN = unknown
  std::vector<std::string> stopped_tasks;  // names of tasks that stopped running
  bool estop_engaged = false;
  std::string estop_source;  // who engaged it, for the reason
  std::string config_error;  // "" = the config is valid
  OperatorRequests requests;
};

struct SupervisorVerdict {
  bool drive_allowed = false;        // armed and no WAIT/STOP active
  double speed_limit_mps = 0.0;      // 0 unless drive_allowed
  Action action = Action::kNone;     // the most restrictive active action
  bool return_to_start = false;      // an active fault asks the mission to head back
  std::string reason;                // the first of `reasons`; "" when driving freely
  std::vector<std::string> reasons;  // every active fault (most restrictive first), "not armed"
  std::vector<Fault> active;  // the faults behind `reasons` (same order, without "not armed")
  bool armed = false;
  bool ready = false;                  // every readiness (pre-arm) check passes
  std::vector<std::string> readiness;  // the failing readiness checks
  std::string arm_refused;             // on a step whose arm request was refused: why
  bool clear_firmware_latch = false;   // send link::ClearLatch (all bits) to the Mega now
};

class Supervisor {
 public:
  // Fails with the reason when the options do not validate.
  static core::StatusOr<Supervisor> Create(const SupervisorOptions& options);

  SupervisorVerdict Step(const SupervisorInputs& in);

  bool armed() const { return armed_; }
  std::int64_t time_regressions() const { return time_regressions_; }
  const SupervisorOptions& options() const { return options_; }

 private:
  explicit Supervisor(const SupervisorOptions& options) : options_(options) {}

  struct Track {
    bool present = false;       // the raw condition at the last step
    core::TimeUs since_us = 0;  // when `present` last changed
    bool engaged = false;       // after hysteresis
    bool latched = false;       // STOP engaged while armed, awaiting resume
    std::string reason;         // from the last step the condition was present
  };

  void Evaluate(const SupervisorInputs& in, core::TimeUs now_us,
                std::array<std::string, kNumFaults>* raw);

  SupervisorOptions options_;
  std::array<Track, kNumFaults> tracks_{};
  bool armed_ = false;
  core::TimeUs start_us_ = -1;
  core::TimeUs last_now_us_ = -1;
  core::TimeUs last_good_fix_us_ = -1;
  bool gnss_weak_but_localised_ = false;
  core::TimeUs resume_until_us_ = -1;
  std::int64_t time_regressions_ = 0;
  bool paused_ = false;  // pause requested, unpause not yet
};

}  // namespace autopilot::safety
