// `autopilot compare A.lcm B.lcm [--channels ...]`: two logs channel by channel, e.g. a replay's
// log against the log it replayed (the outputs replay recomputes, by default).

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/telemetry/log_compare.hpp"
#include "commands.hpp"
#include "task_table.hpp"

namespace autopilot::app {

using namespace autopilot::config;
namespace {

struct CompareArgs {
  std::string a;
  std::string b;
  std::vector<std::string> channels = {kPoseEstimate,   kLidarOdometry, kMapMatch,     kCostmap,
                                       kRoute,          kLocalPath,     kMissionState, kInitialPose,
                                       kControlCommand, kDriveCommand,  kSafetyStatus};
  bool all = false;
};

int RunCompare(const CompareArgs& args) {
  auto rows =
      telemetry::CompareLogs(args.a, args.b, args.all ? std::vector<std::string>{} : args.channels);
  if (!rows.ok()) {
    std::fprintf(stderr, "autopilot: compare: %s\n", rows.status().message().c_str());
    return 2;
  }
  std::printf("%s", telemetry::FormatComparison(*rows).c_str());
  int differ = 0;
  for (const auto& r : *rows) differ += r.same() ? 0 : 1;
  std::printf("%s\n", differ == 0 ? "logs equal on every channel compared"
                                  : (std::to_string(differ) + " channel(s) differ").c_str());
  return differ == 0 ? 0 : 1;
}

}  // namespace

void AddCompareCommand(const CommandContext& ctx) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = ctx.app->add_subcommand(
      "compare",
      "Compare two LCM logs channel by channel (time and bytes of each event); exit 1 if any "
      "differs. By default the channels replay recomputes");
  cmd->add_option("FIRST", args->a, "LCM log (e.g. the one replayed)")->required();
  cmd->add_option("SECOND", args->b, "LCM log (e.g. the replay's --log)")->required();
  cmd->add_option("--channels", args->channels, "Channels to compare")->capture_default_str();
  cmd->add_flag("--all", args->all, "Every channel either log holds")->excludes("--channels");
  OnRun(cmd, ctx, [args] { return RunCompare(*args); });
}

}  // namespace autopilot::app
