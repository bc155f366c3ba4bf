#include "autopilot/safety/supervisor_node.hpp"

#include <cstdio>
#include <utility>

#include "autopilot/core/wall_clock.hpp"

namespace autopilot::safety {

autopilot::operator_command_t SignedCommandMessage(const HmacKey& key, OperatorCommand command) {
  command.hmac = SignCommand(key, command);
  autopilot::operator_command_t m{};
  m.command = command.command;
  m.argument = command.argument;
  m.counter = command.counter;
  m.time_us = command.time_us;
  m.hmac = command.hmac;
  return m;
}

core::StatusOr<std::unique_ptr<SupervisorNode>> SupervisorNode::Create(
    const SupervisorOptions& options, std::optional<CommandAuthenticator> authenticator,
    SupervisorNodeChannels channels, SupervisorNodeHooks hooks) {
  if (!channels.estops || !channels.commands || !channels.status)
    return core::InvalidArgumentError("supervisor node: the e-stop, command and status channels");
  for (const core::ChannelBase* c : channels.required) {
    if (c == nullptr) return core::InvalidArgumentError("supervisor node: a required channel");
  }
  auto supervisor = Supervisor::Create(options);
  if (!supervisor.ok()) return supervisor.status();
  return std::unique_ptr<SupervisorNode>(new SupervisorNode(std::move(supervisor).value(),
                                                            std::move(authenticator),
                                                            std::move(channels), std::move(hooks)));
}

SupervisorNode::SupervisorNode(Supervisor supervisor,
                               std::optional<CommandAuthenticator> authenticator,
                               SupervisorNodeChannels channels, SupervisorNodeHooks hooks)
    : supervisor_(std::move(supervisor)),
      authenticator_(std::move(authenticator)),
      channels_(std::move(channels)),
      hooks_(std::move(hooks)) {}

OperatorRequests SupervisorNode::TakeOperatorInput() {
  OperatorRequests requests;
  while (const auto e = channels_.estops->Pop()) estop_.Apply(e->payload.engage, e->payload.source);
  while (const auto c = channels_.commands->Pop()) {
    const auto& m = c->payload;
    if (!authenticator_) {
      ++commands_rejected_;
      last_command_result_ = "rejected: no operator key configured (safety.operator_key_file)";
      continue;
    }
    const std::int64_t wall_us =
        hooks_.wall_clock_us ? hooks_.wall_clock_us(m.time_us) : core::UnixNowUs();
    const CommandDecision d =
        authenticator_->Check({m.command, m.argument, m.counter, m.time_us, m.hmac}, wall_us);
    if (!d.accepted) {
      ++commands_rejected_;
      last_command_result_ = "rejected: " + d.reason;
      continue;
    }
    ++commands_accepted_;
    last_command_result_ = std::string(CommandKindName(d.kind)) + " accepted";
    requests.arm |= d.kind == CommandKind::kArm;
    requests.disarm |= d.kind == CommandKind::kDisarm;
    requests.resume |= d.kind == CommandKind::kResume;
    requests.pause |= d.kind == CommandKind::kPause;
    requests.unpause |= d.kind == CommandKind::kUnpause;
    if (d.kind == CommandKind::kCancel) {
      last_command_result_ = hooks_.on_cancel ? hooks_.on_cancel()
                                              : "cancel accepted, but this run has no navigation";
    }
    if (d.kind == CommandKind::kGoal) {
      last_command_result_ = hooks_.on_goal ? hooks_.on_goal(m.argument)
                                            : "goal accepted, but this run has no navigation "
                                              "(--goals-from-lcm)";
    }
    if (d.kind == CommandKind::kPose) {
      last_command_result_ = hooks_.on_pose ? hooks_.on_pose(m.argument)
                                            : "pose accepted, but this run has no navigation";
    }
    // calibrate reaches the calibration tools, which run with the service stopped.
  }
  return requests;
}

void SupervisorNode::Step(core::TaskContext& ctx) {
  SupervisorInputs in;
  in.now_us = ctx.now_us;
  in.requests = TakeOperatorInput();
  in.estop_engaged = estop_.engaged();
  in.estop_source = estop_.source();
  in.inputs.reserve(channels_.required.size());
  for (const core::ChannelBase* c : channels_.required) {
    const core::ChannelCounters k = c->counters();
    in.inputs.push_back(
        {c->name(), c->spec().nominal_rate_hz, k.last_publish_time_us, k.last_valid});
  }
  if (const auto m = channels_.mega_state ? channels_.mega_state->Latest() : nullptr) {
    in.firmware.state = m->payload.firmware_state;
    in.firmware.faults = static_cast<std::uint8_t>(m->payload.faults);
    in.firmware.hello_received = m->payload.hello_received;
    in.firmware.protocol_version = m->payload.protocol_version;
    std::sscanf(m->payload.firmware_version.c_str(), "%d.%d.%d", &in.firmware.version_major,
                &in.firmware.version_minor, &in.firmware.version_patch);
    in.battery_main_v = m->payload.battery_main_v;
  }
  if (const auto g = channels_.gnss_fix ? channels_.gnss_fix->Latest() : nullptr) {
    in.gnss.fix_quality = g->payload.has_fix ? g->payload.quality : 0;
    in.gnss.sats_used = g->payload.sats_used;
    in.gnss.hdop = g->payload.hdop;
  }
  // The EKF's health; a stale estimate is not a converged one.
  if (const auto e = channels_.pose ? channels_.pose->Latest() : nullptr) {
    const bool fresh = ctx.now_us - e->header.publish_time_us <= core::FromSeconds(0.2);
    in.ekf.converged = fresh && e->payload.converged;
    in.ekf.heading_only =
        fresh && e->payload.position_initialised && !e->payload.heading_initialised;
    in.ekf.position_std_m = e->payload.position_std_m;
    in.ekf.reason = fresh ? e->payload.status : "EKF output stale";
    if (fresh) in.measured_speed_mps = e->payload.speed_mps;
  }
  // What reaches the motor (the drive gate's output): a request the gate holds back is no
  // evidence of a stuck robot.
  if (const auto c = channels_.drive_command ? channels_.drive_command->Latest() : nullptr;
      c && c->payload.enabled) {
    in.commanded_speed_mps = c->payload.speed_mps;
  }
  if (hooks_.stopped_tasks) in.stopped_tasks = hooks_.stopped_tasks();
  const SupervisorVerdict v = supervisor_.Step(in);
  autopilot::safety_status_t out{};
  out.drive_allowed = v.drive_allowed;
  out.action = ActionName(v.action);
  out.speed_limit_mps = static_cast<float>(v.speed_limit_mps);
  out.armed = v.armed;
  out.ready = v.ready;
  out.clear_firmware_latch = v.clear_firmware_latch;
  out.commands_accepted = commands_accepted_;
  out.commands_rejected = commands_rejected_;
  out.last_command_result = last_command_result_;
  out.readiness = v.readiness;
  out.num_readiness = static_cast<std::int32_t>(out.readiness.size());
  out.reason = v.reason;
  out.failing = v.reasons;
  out.num_checks = static_cast<std::int32_t>(out.failing.size());
  out.return_to_start = v.return_to_start;
  for (const Fault f : v.active) {
    out.faults.push_back(FaultName(f));
    if (out.return_fault.empty() &&
        supervisor_.options().PolicyFor(f).action == Action::kReturnToStart)
      out.return_fault = FaultName(f);
  }
  out.num_faults = static_cast<std::int32_t>(out.faults.size());
  channels_.status->Publish(ctx.now_us, std::move(out));
}

}  // namespace autopilot::safety
