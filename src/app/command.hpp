// Tool subcommands: `autopilot eval ...`, `decode ...`, `estop`, and the ones later modules add
// (route, places, segment, calibration). Each lives in commands/<name>_command.cpp, adds its
// CLI11 subcommands in an Add...Commands function listed in commands/commands.hpp, and reports
// its exit status through the context; main.cpp only dispatches the three modes.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>

namespace autopilot::app {

struct CommandContext {
  CLI::App* app = nullptr;   // top level: `autopilot <name>`
  CLI::App* eval = nullptr;  // `autopilot eval <name>`: estimators on datasets, error figures
  // Set by the callback of the subcommand that ran; main returns it.
  std::optional<int>* exit_code = nullptr;
};

// Runs `fn` as the subcommand's action once its options are parsed; its return is the exit code.
template <typename Fn>
void OnRun(CLI::App* cmd, const CommandContext& ctx, Fn fn) {
  std::optional<int>* out = ctx.exit_code;
  cmd->callback([out, fn = std::move(fn)]() mutable { *out = fn(); });
}

}  // namespace autopilot::app
