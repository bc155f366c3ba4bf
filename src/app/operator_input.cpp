#include "operator_input.hpp"

#include <lcm/lcm-cpp.hpp>

namespace autopilot::app {

using namespace autopilot::config;

namespace {

struct Handlers {
  const core::Clock* clock;
  core::FifoChannel<autopilot::estop_t>* estops;
  core::FifoChannel<autopilot::operator_command_t>* commands;
  void OnEstop(const lcm::ReceiveBuffer*, const std::string&, const autopilot::estop_t* m) {
    estops->Publish(clock->NowUs(), *m);
  }
  void OnCommand(const lcm::ReceiveBuffer*, const std::string&,
                 const autopilot::operator_command_t* m) {
    commands->Publish(clock->NowUs(), *m);
  }
};

}  // namespace

core::StatusOr<std::unique_ptr<OperatorInput>> OperatorInput::Start(
    const std::string& lcm_url, const core::Clock& clock,
    core::FifoChannel<autopilot::estop_t>* estops,
    core::FifoChannel<autopilot::operator_command_t>* commands) {
  std::unique_ptr<OperatorInput> in(new OperatorInput());
  in->lcm_ = std::make_unique<lcm::LCM>(lcm_url);
  if (!in->lcm_->good())
    return core::UnavailableError("cannot open LCM provider '" + lcm_url + "' for operator input");
  auto handlers = std::make_shared<Handlers>(Handlers{&clock, estops, commands});
  in->lcm_->subscribe(kEstop, &Handlers::OnEstop, handlers.get());
  in->lcm_->subscribe(kOperatorCommand, &Handlers::OnCommand, handlers.get());
  OperatorInput* self = in.get();
  in->thread_ = std::thread([self, handlers] {
    // Wakes every 50 ms to see the stop flag; a malformed message is dropped by LCM's decoder.
    while (!self->stop_.load()) self->lcm_->handleTimeout(50);
  });
  return in;
}

OperatorInput::~OperatorInput() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

}  // namespace autopilot::app
