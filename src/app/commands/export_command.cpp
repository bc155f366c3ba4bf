// `autopilot export mcap LOG.lcm OUT.mcap`: an LCM log as MCAP (JSON messages with their JSON
// Schemas, chunked and indexed) for Foxglove, Lichtblick and PlotJuggler.

#include <cstdio>
#include <memory>
#include <string>

#include "autopilot/config/app_config.hpp"
#include "autopilot/telemetry/mcap_export.hpp"
#include "commands.hpp"
#include "data_paths.hpp"
#include "task_table.hpp"
#include "viewers.hpp"

namespace autopilot::app {
namespace {

struct ExportArgs {
  std::string log;
  std::string out;
  std::string compression = "zstd";
  int chunk_kib = 1024;
  bool lcm_only = false;
  std::string config = DataPath("config/robot.toml");
};

int RunExportMcap(const ExportArgs& args) {
  telemetry::McapExportOptions options;
  options.writer.compression = args.compression == "none" ? "" : args.compression;
  options.writer.chunk_size = static_cast<std::size_t>(args.chunk_kib) * 1024U;
  options.foxglove = !args.lcm_only;
  auto config = config::LoadAppConfig(args.config, TaskSpecs());
  if (!config.ok()) {
    std::fprintf(stderr, "autopilot: export mcap: %s\n", config.status().message().c_str());
    return 2;
  }
  options.view = ViewOf(config->vehicle);
  auto stats = telemetry::ExportMcap(args.log, args.out, options);
  if (!stats.ok()) {
    std::fprintf(stderr, "autopilot: export mcap: %s\n", stats.status().message().c_str());
    return 2;
  }
  std::printf(
      "%s: %llu events from %zu channels (%llu as JSON, %llu kept as LCM bytes), %llu in "
      "Foxglove's schemas\n",
      args.out.c_str(), static_cast<unsigned long long>(stats->events), stats->per_channel.size(),
      static_cast<unsigned long long>(stats->json), static_cast<unsigned long long>(stats->raw),
      static_cast<unsigned long long>(stats->foxglove));
  if (stats->raw > 0) std::printf("first kept as bytes: %s\n", stats->first_raw_reason.c_str());
  return 0;
}

}  // namespace

void AddExportCommands(const CommandContext& ctx) {
  CLI::App* exp = ctx.app->add_subcommand("export", "Convert a log for other tools");
  exp->require_subcommand(1);
  auto args = std::make_shared<ExportArgs>();
  CLI::App* mcap = exp->add_subcommand(
      "mcap",
      "An LCM log as MCAP for Foxglove / Lichtblick / PlotJuggler: each channel a topic of JSON "
      "messages with the type's JSON Schema; chunked, indexed, with a summary");
  mcap->add_option("LOG", args->log, "LCM log (autopilot sim/run --log)")->required();
  mcap->add_option("OUT", args->out, "MCAP file to write")->required();
  mcap->add_option("--compression", args->compression, "Chunk compression")
      ->check(CLI::IsMember({"zstd", "none"}))
      ->capture_default_str();
  mcap->add_option("--chunk-kib", args->chunk_kib, "Uncompressed chunk size, KiB")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  mcap->add_option("--config", args->config,
                   "The robot's config: its [vehicle] footprint and sensor mounts for /robot "
                   "and /tf")
      ->capture_default_str();
  mcap->add_flag("--lcm-only", args->lcm_only,
                 "Only the LCM channels, without the topics in Foxglove's schemas (/gnss, /tf, "
                 "/scan, /costmap, /route, /local_path, /robot, /log)");
  OnRun(mcap, ctx, [args] { return RunExportMcap(*args); });
}

}  // namespace autopilot::app
