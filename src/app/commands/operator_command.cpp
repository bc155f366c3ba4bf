// `autopilot command arm|disarm|resume|goal|pose|pause|unpause|cancel [ARGUMENT] --key-file F`:
// an operator command, signed with the robot's operator key (HMAC-SHA256, src/safety/README.md)
// and sent over LCM.

#include <chrono>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>

#include "autopilot/core/wall_clock.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/safety/supervisor_node.hpp"
#include "commands.hpp"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;
namespace {

struct CommandArgs {
  std::string command;
  std::string argument;
  std::string key_file;
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
};

int SendCommand(const CommandArgs& args) {
  const bool needs_argument = args.command == "goal" || args.command == "pose";
  if (needs_argument == args.argument.empty()) {
    std::fprintf(stderr, "autopilot: command %s: %s\n", args.command.c_str(),
                 args.command == "goal"   ? "needs the goal: a place name or \"lat,lon\""
                 : args.command == "pose" ? "needs where the robot stands: a place or \"lat,lon\""
                                          : "takes no argument");
    return 2;
  }
  auto key = safety::HmacKey::LoadFile(args.key_file);
  if (!key.ok()) {
    std::fprintf(stderr, "autopilot: --key-file %s: %s\n", args.key_file.c_str(),
                 key.status().message().c_str());
    return 2;
  }
  lcm::LCM lcm(args.url);
  if (!lcm.good()) {
    std::fprintf(stderr, "autopilot: cannot open LCM provider '%s'\n", args.url.c_str());
    return 2;
  }
  // The wall clock in microseconds is both the signing time and a counter that only grows
  // (the robot rejects a counter at or below the last it accepted).
  const std::int64_t now_us = autopilot::core::UnixNowUs();
  operator_command_t m =
      safety::SignedCommandMessage(*key, {args.command, args.argument, now_us, now_us, ""});
  if (lcm.publish(kOperatorCommand, &m) != 0) {
    std::fprintf(stderr, "autopilot: publishing the command failed\n");
    return 1;
  }
  std::printf(
      "%s%s%s sent on %s (counter %lld); SAFETY_STATUS.last_command_result says how the "
      "robot took it\n",
      m.command.c_str(), m.argument.empty() ? "" : " ", m.argument.c_str(), args.url.c_str(),
      static_cast<long long>(m.counter));
  return 0;
}

}  // namespace

void AddOperatorCommand(const CommandContext& ctx) {
  auto args = std::make_shared<CommandArgs>();
  CLI::App* cmd = ctx.app->add_subcommand(
      "command",
      "Send an operator command (arm, disarm, resume, goal PLACE, pose PLACE, pause, unpause, "
      "cancel) signed with the key");
  cmd->add_option("COMMAND", args->command,
                  "arm, disarm, resume, goal, pose, pause (hold, keeping the goal), unpause or "
                  "cancel (drop the goal)")
      ->required()
      ->check(CLI::IsMember(
          {"arm", "disarm", "resume", "goal", "pose", "pause", "unpause", "cancel"}));
  cmd->add_option("ARGUMENT", args->argument,
                  "goal: a place name of the site's map or \"lat,lon\"; pose: where the robot "
                  "stands (a place, or \"lat,lon\"), which the EKF takes as its position");
  cmd->add_option("--key-file", args->key_file,
                  "The robot's operator key (hex, mode 0600: safety.operator_key_file)")
      ->required();
  cmd->add_option("--lcm-url", args->url, "LCM provider URL of the robot")->capture_default_str();
  OnRun(cmd, ctx, [args] { return SendCommand(*args); });
}

}  // namespace autopilot::app
