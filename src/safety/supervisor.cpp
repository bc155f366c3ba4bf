#include "autopilot/safety/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "firmware/link_protocol.h"

namespace autopilot::safety {

namespace {

std::size_t Index(Fault f) { return static_cast<std::size_t>(f); }

int Severity(Action a) { return static_cast<int>(a); }

bool ValidPolicy(const FaultPolicy& p) {
  return Severity(p.action) >= Severity(Action::kNone) &&
         Severity(p.action) <= Severity(Action::kStop) && p.raise_after_s >= 0 &&
         p.raise_after_s <= 600 && p.clear_after_s >= 0 && p.clear_after_s <= 600;
}

// One health through the first layer; "" when fresh and valid.
std::string CheckOne(const InputCheckOptions& options, const InputHealth& in, core::TimeUs now) {
  const Verdict v = CheckInputs(options, {in}, now);
  return v.reason;
}

bool VersionBelow(int a0, int a1, int a2, int b0, int b1, int b2) {
  if (a0 != b0) return a0 < b0;
  if (a1 != b1) return a1 < b1;
  return a2 < b2;
}

void AppendList(std::string* to, const std::string& item) {
  if (!to->empty()) *to += ", ";
  *to += item;
}

}  // namespace

const char* ActionName(Action action) {
  switch (action) {
    case Action::kNone:
      return "NONE";
    case Action::kCreep:
      return "CREEP";
    case Action::kReturnToStart:
      return "RETURN_TO_START";
    case Action::kWait:
      return "WAIT";
    case Action::kStop:
      return "STOP";
  }
  return "?";
}

const char* FaultName(Fault fault) {
  static constexpr const char* kNames[kNumFaults] = {
      "ESTOP",          "CONFIG_INVALID",   "TASK_STOPPED",     "BUMP_IR",
      "FIRMWARE_FAULT", "FIRMWARE_VERSION", "BATTERY_CRITICAL", "LINK_LOSS",
      "STUCK",          "LIDAR_LOSS",       "INPUT_LOSS",       "EKF_UNHEALTHY",
      "EKF_NO_HEADING", "CAMERA_LOSS",      "GNSS_LOSS",        "BATTERY_LOW",
      "PAUSED"};
  const std::size_t i = Index(fault);
  return i < kNumFaults ? kNames[i] : "?";
}

const FaultPolicy& SupervisorOptions::PolicyFor(Fault fault) const {
  switch (fault) {
    case Fault::kEstop:
      return estop;
    case Fault::kConfigInvalid:
      return config_invalid;
    case Fault::kTaskStopped:
      return task_stopped;
    case Fault::kBumpIr:
      return bump_ir;
    case Fault::kFirmwareFault:
      return firmware_fault;
    case Fault::kFirmwareVersion:
      return firmware_version;
    case Fault::kBatteryCritical:
      return battery_critical;
    case Fault::kLinkLoss:
      return link_loss;
    case Fault::kStuck:
      return stuck;
    case Fault::kLidarLoss:
      return lidar_loss;
    case Fault::kInputLoss:
      return input_loss;
    case Fault::kEkfUnhealthy:
      return ekf_unhealthy;
    case Fault::kEkfNoHeading:
      return ekf_no_heading;
    case Fault::kCameraLoss:
      return camera_loss;
    case Fault::kGnssLoss:
      return gnss_loss;
    case Fault::kPaused:
      return paused;
    case Fault::kBatteryLow:
    case Fault::kCount:
      break;
  }
  return battery_low;
}

core::Status SupervisorOptions::Validate() const {
  AUTOPILOT_RETURN_IF_ERROR(inputs.Validate());
  if (!(max_speed_mps > 0 && max_speed_mps <= 10))
    return core::InvalidArgumentError("max_speed_mps must be in (0, 10]");
  if (!(creep_speed_mps > 0 && creep_speed_mps <= max_speed_mps))
    return core::InvalidArgumentError("creep_speed_mps must be in (0, max_speed_mps]");
  if (gnss_min_sats < 0 || gnss_min_sats > 64)
    return core::InvalidArgumentError("gnss_min_sats must be in [0, 64]");
  if (!(gnss_max_hdop > 0)) return core::InvalidArgumentError("gnss_max_hdop must be > 0");
  if (!(ekf_max_position_std_m > 0))
    return core::InvalidArgumentError("ekf_max_position_std_m must be > 0");
  if (!(battery_critical_v > 0 && battery_low_v > battery_critical_v))
    return core::InvalidArgumentError("need battery_low_v > battery_critical_v > 0");
  if (!(stuck_min_command_mps > 0 && stuck_max_speed_mps >= 0 &&
        stuck_max_speed_mps < stuck_min_command_mps)) {
    return core::InvalidArgumentError("need stuck_min_command_mps > stuck_max_speed_mps >= 0");
  }
  const int versions[4] = {expected_protocol_version, min_firmware_major, min_firmware_minor,
                           min_firmware_patch};
  for (int v : versions) {
    if (v < 0 || v > 255)
      return core::InvalidArgumentError("protocol and firmware versions must be in [0, 255]");
  }
  if (!(resume_valid_s > 0 && resume_valid_s <= 600))
    return core::InvalidArgumentError("resume_valid_s must be in (0, 600]");
  for (std::size_t i = 0; i < kNumFaults; ++i) {
    const Fault f = static_cast<Fault>(i);
    if (!ValidPolicy(PolicyFor(f))) {
      return core::InvalidArgumentError(std::string("policy ") + FaultName(f) +
                                        ": action unknown or times outside [0, 600] s");
    }
  }
  return core::Status::Ok();
}

core::StatusOr<Supervisor> Supervisor::Create(const SupervisorOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return Supervisor(options);
}

void Supervisor::Evaluate(const SupervisorInputs& in, core::TimeUs now,
                          std::array<std::string, kNumFaults>* raw) {
  auto set = [raw](Fault f, std::string reason) { (*raw)[Index(f)] = std::move(reason); };

  if (in.estop_engaged) {
    set(Fault::kEstop,
        in.estop_source.empty() ? "e-stop engaged" : "e-stop engaged by " + in.estop_source);
  }
  if (!in.config_error.empty()) set(Fault::kConfigInvalid, "config invalid: " + in.config_error);
  if (!in.stopped_tasks.empty()) {
    std::string names;
    for (const std::string& t : in.stopped_tasks) AppendList(&names, t);
    set(Fault::kTaskStopped,
        (in.stopped_tasks.size() == 1 ? "task " : "tasks ") + names + " stopped running");
  }

  // Channel healths: the named ones are their own faults, the rest one "input loss".
  bool gnss_channel_lost = false;
  std::string other_inputs;
  for (const InputHealth& h : in.inputs) {
    const std::string why = CheckOne(options_.inputs, h, now);
    if (why.empty()) continue;
    if (h.name == options_.lidar_channel) {
      set(Fault::kLidarLoss, "lidar lost: " + why);
    } else if (h.name == options_.camera_channel) {
      set(Fault::kCameraLoss, "camera lost: " + why);
    } else if (h.name == options_.link_channel) {
      set(Fault::kLinkLoss, "link down: " + why);
    } else if (h.name == options_.gnss_channel) {
      gnss_channel_lost = true;
    } else {
      AppendList(&other_inputs, why);
    }
  }
  if (!other_inputs.empty()) set(Fault::kInputLoss, other_inputs);

  // The firmware.
  const FirmwareStatus& fw = in.firmware;
  if (fw.state == link::kFailsafe && (*raw)[Index(Fault::kLinkLoss)].empty()) {
    set(Fault::kLinkLoss, "link down: firmware in FAILSAFE (no drive command within its timeout)");
  }
  constexpr int kLatching =
      link::kFaultBump | link::kFaultIrLeft | link::kFaultIrCentre | link::kFaultIrRight;
  if (fw.state == link::kStopLatched || (fw.faults & kLatching) != 0) {
    std::string what;
    if (fw.faults & link::kFaultBump) AppendList(&what, "bump");
    if (fw.faults & link::kFaultIrLeft) AppendList(&what, "IR left");
    if (fw.faults & link::kFaultIrCentre) AppendList(&what, "IR centre");
    if (fw.faults & link::kFaultIrRight) AppendList(&what, "IR right");
    set(Fault::kBumpIr, "firmware stop latched" + (what.empty() ? "" : ": " + what));
  }
  if ((fw.faults & (link::kFaultImu | link::kFaultServo)) != 0) {
    std::string what;
    if (fw.faults & link::kFaultImu) AppendList(&what, "IMU");
    if (fw.faults & link::kFaultServo) AppendList(&what, "steering servo");
    set(Fault::kFirmwareFault, "firmware fault: " + what);
  }
  char line[160];
  if (!fw.hello_received) {
    set(Fault::kFirmwareVersion, "firmware version unknown: no Hello from the firmware");
  } else if (fw.protocol_version != options_.expected_protocol_version) {
    std::snprintf(line, sizeof(line),
                  "firmware version %d.%d.%d, protocol %d; host expects protocol %d",
                  fw.version_major, fw.version_minor, fw.version_patch, fw.protocol_version,
                  options_.expected_protocol_version);
    set(Fault::kFirmwareVersion, line);
  } else if (VersionBelow(fw.version_major, fw.version_minor, fw.version_patch,
                          options_.min_firmware_major, options_.min_firmware_minor,
                          options_.min_firmware_patch)) {
    std::snprintf(line, sizeof(line), "firmware version %d.%d.%d older than %d.%d.%d required",
                  fw.version_major, fw.version_minor, fw.version_patch, options_.min_firmware_major,
                  options_.min_firmware_minor, options_.min_firmware_patch);
    set(Fault::kFirmwareVersion, line);
  }

  // Battery: NaN compares false, so an unknown voltage raises nothing.
  const double v = in.battery_main_v;
  if (v < options_.battery_critical_v) {
    std::snprintf(line, sizeof(line), "battery critical: %.1f V < %.1f V", v,
                  options_.battery_critical_v);
    set(Fault::kBatteryCritical, line);
  }
  if (v < options_.battery_low_v) {
    std::snprintf(line, sizeof(line), "battery low: %.1f V < %.1f V", v, options_.battery_low_v);
    set(Fault::kBatteryLow, line);
  }

  // Stuck: commanded motion, no movement; its policy's raise time is how long.
  if (std::abs(in.commanded_speed_mps) >= options_.stuck_min_command_mps &&
      std::abs(in.measured_speed_mps) < options_.stuck_max_speed_mps) {
    const Track& t = tracks_[Index(Fault::kStuck)];
    const core::TimeUs since = t.present ? t.since_us : now;
    std::snprintf(line, sizeof(line), "stuck: commanded %.2f m/s, moving %.2f m/s for %.1f s",
                  in.commanded_speed_mps, in.measured_speed_mps, core::ToSeconds(now - since));
    set(Fault::kStuck, line);
  }

  // GNSS: DR (6) is not a fix; weak geometry is no usable fix either.
  const GnssStatus& g = in.gnss;
  const bool has_fix = !gnss_channel_lost && g.fix_quality > 0 && g.fix_quality != 6;
  const bool enough_sats = g.sats_used >= options_.gnss_min_sats;
  const bool good_hdop = g.hdop < 0 || g.hdop <= options_.gnss_max_hdop;
  // A fix with weak geometry while the EKF is converged and within its position limit is a
  // reason to creep, not to refuse arming: the EKF's own check is the localisation readiness
  // (beside buildings the HDOP can stay above the limit for minutes).
  const bool ekf_good =
      in.ekf.converged && !(in.ekf.position_std_m > options_.ekf_max_position_std_m);
  gnss_weak_but_localised_ = has_fix && ekf_good && !(enough_sats && good_hdop);
  if (has_fix && enough_sats && good_hdop) {
    last_good_fix_us_ = now;
  } else {
    const core::TimeUs since = last_good_fix_us_ >= 0 ? last_good_fix_us_ : start_us_;
    const double for_s = core::ToSeconds(now - since);
    if (!has_fix) {
      std::snprintf(line, sizeof(line), "no GNSS fix for %.0f s", for_s);
      set(Fault::kGnssLoss, line);
    } else if (!enough_sats) {
      std::snprintf(line, sizeof(line), "GNSS fix weak: %d satellites < %d for %.0f s", g.sats_used,
                    options_.gnss_min_sats, for_s);
      set(Fault::kGnssLoss, line);
    } else {
      std::snprintf(line, sizeof(line), "GNSS fix weak: HDOP %.1f > %.1f for %.0f s", g.hdop,
                    options_.gnss_max_hdop, for_s);
      set(Fault::kGnssLoss, line);
    }
  }

  // EKF: unknown std with a converged flag is accepted; a known one must be small.
  if (!in.ekf.converged && in.ekf.heading_only) {
    set(Fault::kEkfNoHeading, "EKF has no heading yet: " + in.ekf.reason);
  } else if (!in.ekf.converged) {
    set(Fault::kEkfUnhealthy, in.ekf.reason.empty() ? std::string("EKF not converged")
                                                    : "EKF not converged: " + in.ekf.reason);
  } else if (in.ekf.position_std_m > options_.ekf_max_position_std_m) {
    std::snprintf(line, sizeof(line), "EKF position std %.2f m > %.2f m", in.ekf.position_std_m,
                  options_.ekf_max_position_std_m);
    set(Fault::kEkfUnhealthy, line);
  }
}

SupervisorVerdict Supervisor::Step(const SupervisorInputs& in) {
  core::TimeUs now = in.now_us;
  if (last_now_us_ >= 0 && now < last_now_us_) {
    ++time_regressions_;
    now = last_now_us_;
  }
  last_now_us_ = now;
  if (start_us_ < 0) start_us_ = now;

  if (in.requests.pause) paused_ = true;
  if (in.requests.unpause) paused_ = false;
  std::array<std::string, kNumFaults> raw{};
  Evaluate(in, now, &raw);
  if (paused_) raw[Index(Fault::kPaused)] = "paused by the operator (unpause to go on)";

  // Hysteresis.
  for (std::size_t i = 0; i < kNumFaults; ++i) {
    const FaultPolicy& p = options_.PolicyFor(static_cast<Fault>(i));
    Track& t = tracks_[i];
    if (p.action == Action::kNone) {
      t = Track{};
      continue;
    }
    const bool present = !raw[i].empty();
    if (present) t.reason = raw[i];
    if (present != t.present) {
      t.present = present;
      t.since_us = now;
    }
    const core::DurationUs held_us = now - t.since_us;
    if (!t.engaged && present && held_us >= core::FromSeconds(p.raise_after_s)) {
      t.engaged = true;
    } else if (t.engaged && !present && held_us >= core::FromSeconds(p.clear_after_s)) {
      t.engaged = false;
    }
  }

  SupervisorVerdict out;
  // Readiness: every enabled raw condition (stuck and no heading aside: they need motion), and any
  // STOP or WAIT still clearing.
  for (std::size_t i = 0; i < kNumFaults; ++i) {
    const Fault f = static_cast<Fault>(i);
    const Action a = options_.PolicyFor(f).action;
    if (a == Action::kNone || f == Fault::kStuck || f == Fault::kEkfNoHeading) continue;
    if (f == Fault::kGnssLoss && gnss_weak_but_localised_) continue;
    const Track& t = tracks_[i];
    if (t.present) {
      out.readiness.push_back(t.reason);
    } else if (t.engaged && Severity(a) >= Severity(Action::kWait)) {
      out.readiness.push_back(t.reason + " (clearing)");
    }
  }
  out.ready = out.readiness.empty();

  // Operator requests.
  if (in.requests.disarm) armed_ = false;
  const bool arm_wanted = (in.requests.arm && !in.requests.disarm) || options_.auto_arm;
  if (arm_wanted && !armed_) {
    if (out.ready) {
      armed_ = true;
      for (Track& t : tracks_) t.latched = false;  // ready: every cause is gone
    } else if (in.requests.arm) {
      out.arm_refused = "arm refused: " + out.readiness.front();
    }
  }
  if (in.requests.resume) resume_until_us_ = now + core::FromSeconds(options_.resume_valid_s);
  const bool resume_active = resume_until_us_ >= 0 && now <= resume_until_us_;

  // STOP latches.
  for (std::size_t i = 0; i < kNumFaults; ++i) {
    Track& t = tracks_[i];
    const bool stop = options_.PolicyFor(static_cast<Fault>(i)).action == Action::kStop;
    if (stop && t.engaged && armed_) t.latched = true;
    if (t.latched && !t.engaged && resume_active) t.latched = false;
  }
  out.clear_firmware_latch = resume_active && tracks_[Index(Fault::kBumpIr)].present;

  // The verdict: most restrictive first, then fault order.
  for (int sev = Severity(Action::kStop); sev > Severity(Action::kNone); --sev) {
    for (std::size_t i = 0; i < kNumFaults; ++i) {
      const Track& t = tracks_[i];
      const Fault f = static_cast<Fault>(i);
      if (Severity(options_.PolicyFor(f).action) != sev || !(t.engaged || t.latched)) continue;
      out.active.push_back(f);
      out.reasons.push_back(t.engaged ? t.reason : t.reason + " (gone; resume to drive)");
      if (out.action == Action::kNone) out.action = static_cast<Action>(sev);
    }
  }
  bool creep = false;
  for (Fault f : out.active) {
    const Action a = options_.PolicyFor(f).action;
    if (a == Action::kCreep) creep = true;
    if (a == Action::kReturnToStart) out.return_to_start = true;
  }
  out.armed = armed_;
  if (!armed_) out.reasons.push_back("not armed");
  out.drive_allowed = armed_ && Severity(out.action) < Severity(Action::kWait);
  if (out.drive_allowed)
    out.speed_limit_mps = creep ? options_.creep_speed_mps : options_.max_speed_mps;
  if (!out.reasons.empty()) out.reason = out.reasons.front();
  return out;
}

}  // namespace autopilot::safety
