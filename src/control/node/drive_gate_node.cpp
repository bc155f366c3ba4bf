#include "autopilot/control/drive_gate_node.hpp"

namespace autopilot::control {
namespace {

DriveInput FromCommand(const core::MessagePtr<autopilot::drive_command_t>& m) {
  DriveInput in;
  if (!m) return in;
  in.present = true;
  in.valid = m->header.valid;
  in.publish_time_us = m->header.publish_time_us;
  in.allowed = m->payload.enabled;
  in.speed_mps = m->payload.speed_mps;
  in.steering_rad = m->payload.steering_rad;
  return in;
}

DriveInput FromSafety(const core::MessagePtr<autopilot::safety_status_t>& m) {
  DriveInput in;
  if (!m) return in;
  in.present = true;
  in.valid = m->header.valid;
  in.publish_time_us = m->header.publish_time_us;
  in.allowed = m->payload.drive_allowed;
  in.speed_limit_mps = m->payload.speed_limit_mps;
  in.reason = m->payload.reason;
  return in;
}

}  // namespace

core::StatusOr<std::unique_ptr<DriveGateNode>> DriveGateNode::Create(
    const DriveGateOptions& options, DriveGateChannels channels) {
  if (const core::Status s = options.Validate(); !s.ok()) return s;
  if (channels.drive == nullptr)
    return core::InvalidArgumentError("drive gate node: no DRIVE_COMMAND channel");
  return std::unique_ptr<DriveGateNode>(new DriveGateNode(options, channels));
}

void DriveGateNode::Step(core::TaskContext& ctx) {
  const auto command = channels_.control ? channels_.control->Latest() : nullptr;
  const auto safety = channels_.safety ? channels_.safety->Latest() : nullptr;
  Publish(Decide(options_, FromCommand(command), FromSafety(safety), ctx.now_us, stopped()),
          ctx.now_us);
}

void DriveGateNode::PublishZero(core::TimeUs now_us, const std::string& reason) {
  DriveDecision zero;
  zero.reason = reason;
  Publish(zero, now_us);
}

void DriveGateNode::Publish(const DriveDecision& d, core::TimeUs now_us) {
  autopilot::drive_command_t out{};
  out.enabled = d.enabled;
  out.speed_mps = d.speed_mps;
  out.steering_rad = d.steering_rad;
  out.reason = d.reason;
  channels_.drive->Publish(now_us, out);
}

}  // namespace autopilot::control
