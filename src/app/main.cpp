// autopilot: the one binary. `autopilot sim | run | replay` and the tool subcommands, see --help.

#include <CLI/CLI.hpp>
#include <json/writer.h>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include "autopilot.hpp"
#include "campaign.hpp"
#include "data_paths.hpp"
#include "autopilot/config/app_config.hpp"
#include "autopilot/planning/navigation_graph.hpp"
#include "autopilot/sim/site.hpp"
#include "commands/commands.hpp"
#include "service.hpp"
#include "task_table.hpp"
#include "version.hpp"

namespace {

using autopilot::app::LaunchOptions;
using autopilot::app::Mode;

struct Flags {
  std::string config;
  double duration_s = 0.0;
  std::int64_t seed = 1;
  double speed = 1.0;
  std::string log;
  std::string log_dir;
  std::string lcm_url;
  int foxglove_port = -2;  // -2: not given
  int web_port = -2;
  std::string replay_log;
  std::string firmware_elf;
  std::string goal;
  std::string report;
  std::string task_times;
  std::string mcap;
  std::string site;   // a site folder or its site.toml: replaces the config's [site]
  std::string start;  // sim: the start place (replaces sim.start_place); run: where it stands
  int campaign = 0;
  int campaign_only = -1;
  std::string fault;
  std::string result;
  bool faults = false;
  bool goals_from_lcm = false;
  bool goals_from_web = false;
  std::string fleet;
};

void AddMission(CLI::App* cmd, Flags* f) {
  cmd->add_option("--goal", f->goal,
                  "Deliver to this place of the site's map (a name, or \"lat,lon\"): route from "
                  "the estimated position, drive, stop at the goal; then exit (0: arrived)");
  cmd->add_option("--report", f->report,
                  "With --goal: write the mission report picture (map, route, driven path) here");
  cmd->add_flag("--goals-from-lcm", f->goals_from_lcm,
                "Wait for the operator's goals (authenticated OPERATOR_COMMAND goal, see "
                "`autopilot command`) and deliver them one after another; a new goal replaces "
                "the one being driven")
      ->excludes("--goal");
  cmd->add_flag("--goals-from-web", f->goals_from_web,
                "The same, with the goals from the delivery page: serves it ([web] on, printed "
                "as web: http://...) and takes the goals its users send")
      ->excludes("--goal");
  cmd->add_option("--fleet", f->fleet,
                  "A robot of a fleet: this config (an overlay of the robot's, with its [fleet] "
                  "block: broker, TLS, serial) instead of --config; the goals are the fleet "
                  "manager's VDA 5050 orders")
      ->check(CLI::ExistingFile)
      ->excludes("--goal");
}

void AddCommon(CLI::App* cmd, Flags* f, const std::string& default_config, bool virtual_clock) {
  cmd->add_option("--config", f->config, "Config file (TOML), read strictly")
      ->default_val(default_config)
      ->check(CLI::ExistingFile);
  cmd->add_option("--duration", f->duration_s,
                  "Stop after this many seconds of process time; 0 = until SIGINT/SIGTERM")
      ->default_val(0.0)
      ->check(CLI::Range(0.0, 1e7));
  CLI::Option* log =
      cmd->add_option("--log", f->log, "Write every published LCM message to this LCM log file");
  cmd->add_option("--log-dir", f->log_dir,
                  "Like --log, to a new file autopilot-<mode>-<UTC time>.lcm in this folder (never "
                  "overwrites)")
      ->excludes(log);
  cmd->add_option("--mcap", f->mcap,
                  "With --log or --log-dir: at exit, the log also as MCAP here (as `autopilot "
                  "export mcap`: Foxglove's schemas, chunked and indexed)");
  cmd->add_option("--lcm-url", f->lcm_url,
                  "LCM provider URL, overrides telemetry.lcm_url; \"\" disables network telemetry");
  cmd->add_option("--foxglove-port", f->foxglove_port,
                  "Serve Foxglove's WebSocket protocol on this port (0: any free port, printed), "
                  "overriding [foxglove]; -1: not at all")
      ->check(CLI::Range(-1, 65535));
  cmd->add_option("--web-port", f->web_port,
                  "Serve the delivery page on this port (0: any free port, printed), overriding "
                  "[web]; -1: not at all")
      ->check(CLI::Range(-1, 65535));
  cmd->add_option("--task-times", f->task_times,
                  "At exit, write each task's budget and timing here (JSON): exec_us (the step's "
                  "model on the virtual clock), this host's cpu_us and wall_us per activation, "
                  "p50/p99/max");
  cmd->add_option("--site", f->site,
                  "A site folder (`autopilot site init`) or its site.toml; replaces the config's "
                  "[site] settings");
  if (virtual_clock) {
    cmd->add_option("--speed", f->speed,
                    "Virtual clock speed: 1 = real time, 0 = as fast as possible")
        ->check(CLI::Range(0.0, 1000.0));
  }
}

// A new file name in `dir` for this run; the wall-clock time is only in the name, never in the log.
std::string NewLogPath(const std::string& dir, const char* mode) {
  std::filesystem::create_directories(dir);
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &utc);
  const std::string base = dir + "/autopilot-" + mode + "-" + stamp;
  std::string path = base + ".lcm";
  for (int n = 1; std::filesystem::exists(path); ++n)
    path = base + "-" + std::to_string(n) + ".lcm";
  return path;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "autopilot: campus delivery robot autopilot (one process, fixed-rate tasks, LCM telemetry)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("autopilot ") + autopilot::app::kVersion);
  // One set of flags per subcommand: CLI11 writes an option's default into its variable when
  // the option is declared, so shared variables would take the last subcommand's defaults.
  Flags sim_flags;
  Flags run_flags;
  Flags replay_flags;

  CLI::App* sim =
      app.add_subcommand("sim", "Run the task graph on the virtual clock in simulation");
  AddCommon(sim, &sim_flags, autopilot::app::DataPath("config/sim.toml"), true);
  sim->add_option("--firmware", sim_flags.firmware_elf,
                  "Run this Mega firmware ELF in simavr instead of the built-in Mega model")
      ->check(CLI::ExistingFile);
  sim->add_option("--seed", sim_flags.seed, "Seed of every random draw of the simulation")
      ->default_val(1);
  AddMission(sim, &sim_flags);
  sim->add_option("--start", sim_flags.start,
                  "Start at this place of the site (replaces sim.start_place; with --site, the "
                  "config's start may not be on that site)");
  sim->add_option("--campaign", sim_flags.campaign,
                  "Run this many deliveries between random named places (seeded by --seed), with "
                  "obstacles on the routes and a GNSS outage each; prints one line per mission")
      ->check(CLI::Range(1, 10000))
      ->excludes("--goal");
  sim->add_option("--campaign-only", sim_flags.campaign_only,
                  "With --campaign N: run only mission K (0-based) of those N, as in the campaign")
      ->check(CLI::Range(0, 9999))
      ->needs("--campaign");
  sim->add_option("--fault", sim_flags.fault,
                  "With --campaign: inject this fault into each mission at a seeded time and judge "
                  "each mission by the truth against the fault's expected outcome (--faults)")
      ->needs("--campaign");
  sim->add_option("--result", sim_flags.result,
                  "With --campaign: append one JSON object per mission to this file")
      ->needs("--campaign");
  sim->add_flag("--faults", sim_flags.faults,
                "Print the proving ground's faults and their expected outcomes, and exit");

  CLI::App* run =
      app.add_subcommand("run", "Drive the robot: steady clock, real devices (systemd service)");
  AddCommon(run, &run_flags, autopilot::app::DataPath("config/robot.toml"), false);
  AddMission(run, &run_flags);
  run->add_option("--at", run_flags.start,
                  "The place of the site's map the robot stands at: with a mission, the EKF takes "
                  "it as its position when GNSS gives none within navigation.start_pose_after_s");

  CLI::App* replay =
      app.add_subcommand("replay", "Play an LCM log through the pipeline on the virtual clock");
  AddCommon(replay, &replay_flags, autopilot::app::DataPath("config/sim.toml"), true);
  replay->add_option("LOG", replay_flags.replay_log, "LCM log to replay")
      ->required()
      ->check(CLI::ExistingFile);

  // `autopilot tasks`: the table as this config runs it, with a mission (the service's
  // --goals-from-lcm), built as the run would be and checked, without starting anything.
  std::string tasks_config = autopilot::app::DataPath("config/sim.toml");
  std::string tasks_mode = "sim";
  CLI::App* tasks =
      app.add_subcommand("tasks",
                         "Print the task table as the robot will run it: rate or trigger, budget, "
                         "priority, CPU, inputs -> outputs");
  tasks->add_option("--config", tasks_config, "Configuration file (TOML)")
      ->check(CLI::ExistingFile);
  tasks->add_option("--mode", tasks_mode, "sim or run (the robot: steady clock, its devices)")
      ->check(CLI::IsMember({"sim", "run"}));

  // Tool subcommands (decode, eval, estop, ...): commands/commands.hpp lists them.
  CLI::App* eval =
      app.add_subcommand("eval", "Evaluate an estimator on a dataset and print its error figures");
  eval->require_subcommand(1);
  std::optional<int> tool_exit;
  const autopilot::app::CommandContext commands{&app, eval, &tool_exit};
  for (auto add : autopilot::app::kAddCommands) add(commands);

  bool lcm_url_given = false;
  try {
    app.parse(argc, argv);
    for (CLI::App* cmd : {sim, run, replay}) {
      if (cmd->parsed() && cmd->count("--lcm-url") > 0) lcm_url_given = true;
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  if (tool_exit.has_value()) return *tool_exit;
  if (sim->parsed() && sim_flags.faults) {
    std::printf("%s", autopilot::app::FaultTableMarkdown().c_str());
    return 0;
  }
  if (tasks->parsed()) {
    LaunchOptions t;
    t.mode = tasks_mode == "run" ? Mode::kRun : Mode::kSim;
    t.config_path = tasks_config;
    t.lcm_url = "";
    t.foxglove_port = -1;
    t.web_port = -1;
    t.goals_from_lcm = true;
    auto pilot = autopilot::app::Autopilot::Create(t);
    if (!pilot.ok()) {
      std::fprintf(stderr, "autopilot: %s\n", pilot.status().ToString().c_str());
      return 2;
    }
    std::printf("%s", autopilot::app::FormatTaskTable((*pilot)->tasks()).c_str());
    return 0;
  }

  LaunchOptions launch;
  launch.mode = sim->parsed() ? Mode::kSim : run->parsed() ? Mode::kRun : Mode::kReplay;
  Flags& f = launch.mode == Mode::kSim   ? sim_flags
             : launch.mode == Mode::kRun ? run_flags
                                         : replay_flags;
  if (launch.mode == Mode::kReplay && replay->count("--speed") == 0)
    f.speed = 0.0;  // replay: fast by default
  launch.config_path = f.fleet.empty() ? f.config : f.fleet;
  launch.fleet_required = !f.fleet.empty();
  launch.duration_s = f.duration_s;
  launch.seed = f.seed;
  launch.speed = f.speed;
  launch.log_path = f.log;
  if (!f.log_dir.empty()) {
    try {
      launch.log_path = NewLogPath(f.log_dir, autopilot::app::ModeName(launch.mode));
    } catch (const std::filesystem::filesystem_error& e) {
      std::fprintf(stderr, "autopilot: --log-dir %s: %s\n", f.log_dir.c_str(), e.what());
      return 2;
    }
    std::fprintf(stderr, "autopilot: logging to %s\n", launch.log_path.c_str());
  }
  if (!f.mcap.empty() && launch.log_path.empty()) {
    std::fprintf(stderr, "autopilot: --mcap %s needs --log or --log-dir: the MCAP file is "
                         "made from the LCM log at exit\n", f.mcap.c_str());
    return 2;
  }
  launch.mcap_path = f.mcap;
  if (lcm_url_given) launch.lcm_url = f.lcm_url;
  if (f.foxglove_port != -2) launch.foxglove_port = f.foxglove_port;
  if (f.web_port != -2) launch.web_port = f.web_port;
  launch.replay_log = f.replay_log;
  launch.firmware_elf = f.firmware_elf;
  launch.goal = f.goal;
  launch.report_png = f.report;
  launch.goals_from_lcm = f.goals_from_lcm || f.goals_from_web;
  launch.serve_web = f.goals_from_web;
  launch.start_place = f.start;
  if (!f.site.empty()) launch.site_path = autopilot::sim::SiteSettingsPath(f.site);

  if (f.campaign > 0) {
    if (f.campaign_only >= f.campaign) {
      std::fprintf(stderr, "autopilot: --campaign-only %d: the campaign has missions 0..%d\n",
                   f.campaign_only, f.campaign - 1);
      return 2;
    }
    autopilot::app::CampaignRun campaign;
    campaign.count = f.campaign;
    campaign.only = f.campaign_only;
    campaign.fault = f.fault.empty() ? "none" : f.fault;
    campaign.judge_in_line = !f.fault.empty();
    campaign.result_path = f.result;
    return autopilot::app::RunCampaign(launch, campaign);
  }
  if (launch.mode == Mode::kSim && launch.speed == 0.0 && launch.duration_s == 0.0 &&
      (launch.goal.empty() || launch.goals_from_lcm)) {
    std::fprintf(stderr, "autopilot: sim --speed 0 runs as fast as it can: give --duration\n");
    return 2;
  }

  // Signals are blocked before any other thread starts, so only the watcher receives them. A
  // signal during start-up is kept (stop_requested) and honoured as soon as the pilot exists.
  // Declared before the watcher: the pilot outlives the watcher thread that calls into it.
  std::unique_ptr<autopilot::app::Autopilot> pilot;
  std::atomic<autopilot::app::Autopilot*> pilot_ptr{nullptr};
  std::atomic<bool> stop_requested{false};
  autopilot::app::ServiceWatcher watcher({
      .on_signal =
          [&](int) {
            stop_requested.store(true);
            if (auto* p = pilot_ptr.load()) p->RequestStop();
          },
      .ready =
          [&] {
            auto* p = pilot_ptr.load();
            if (p == nullptr || !p->started()) return false;
            for (const auto& w : p->StartupWarnings())
              std::fprintf(stderr, "autopilot: warning: %s\n", w.c_str());
            return true;
          },
      .alive =
          [&] {
            auto* p = pilot_ptr.load();
            return p ? p->CheckAlive() : autopilot::core::Status::Ok();
          },
  });

  auto created = autopilot::app::Autopilot::Create(launch);
  if (!created.ok()) {
    std::fprintf(stderr, "autopilot: %s\n", created.status().ToString().c_str());
    return 2;
  }
  pilot = std::move(created).value();
  pilot_ptr.store(pilot.get());
  if (stop_requested.load()) pilot->RequestStop();
  const autopilot::app::RunSummary summary = pilot->Run();
  std::fprintf(stderr, "autopilot %s: stopped at t=%.3f s, %lld messages encoded, %lld logged\n",
               autopilot::app::ModeName(launch.mode),
               autopilot::core::ToSeconds(summary.virtual_end_us),
               static_cast<long long>(summary.encoded), static_cast<long long>(summary.logged));
  if (!f.task_times.empty()) {
    std::ofstream out(f.task_times);
    out << autopilot::app::TaskTimesJson(summary) << "\n";
    if (!out) std::fprintf(stderr, "autopilot: cannot write %s\n", f.task_times.c_str());
  }
  if (summary.mission) {
    std::printf("%s\n", summary.mission->line.c_str());
    std::fflush(stdout);
    return summary.mission->arrived ? 0 : summary.mission->returned ? 3 : 1;
  }
  return 0;
}
