// `autopilot estop [--release]`: the operator e-stop over LCM, from any machine on the network.

#include <chrono>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <thread>

#include "autopilot/estop_t.hpp"
#include "commands.hpp"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;
namespace {

struct EstopArgs {
  bool release = false;
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  std::string source = "autopilot estop";
};

int SendEstop(const EstopArgs& args) {
  lcm::LCM lcm(args.url);
  if (!lcm.good()) {
    std::fprintf(stderr, "autopilot: cannot open LCM provider '%s'\n", args.url.c_str());
    return 2;
  }
  estop_t m{};
  m.engage = !args.release;
  m.source = args.source;
  // Three copies 20 ms apart: UDP multicast may drop one; the robot latches on the first.
  for (int i = 0; i < 3; ++i) {
    if (lcm.publish(kEstop, &m) != 0) {
      std::fprintf(stderr, "autopilot: publishing the e-stop failed\n");
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::printf("e-stop %s sent on %s\n", m.engage ? "engage" : "release", args.url.c_str());
  return 0;
}

}  // namespace

void AddEstopCommand(const CommandContext& ctx) {
  auto args = std::make_shared<EstopArgs>();
  CLI::App* estop =
      ctx.app->add_subcommand("estop", "Send the operator e-stop over LCM (no key needed)");
  estop->add_flag("--release", args->release,
                  "Release the e-stop (driving again needs an authenticated resume)");
  estop->add_option("--lcm-url", args->url, "LCM provider URL of the robot")->capture_default_str();
  estop->add_option("--source", args->source, "Who sends it, shown in the robot's reason")
      ->capture_default_str();
  OnRun(estop, ctx, [args] { return SendEstop(*args); });
}

}  // namespace autopilot::app
