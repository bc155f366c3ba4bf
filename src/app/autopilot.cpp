#include "autopilot.hpp"

#include <json/value.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "autopilot/config/app_config.hpp"
#include "autopilot/control/drive_gate_node.hpp"
#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/runner.hpp"
#include "autopilot/core/wall_clock.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/estimation/estimation_graph.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/road_segmentation_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/planning/navigation_graph.hpp"
#include "autopilot/run_info_t.hpp"
#include "autopilot/safety/operator_commands.hpp"
#include "autopilot/safety/supervisor_node.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "autopilot/mapping/routing_map.hpp"
#include "autopilot/telemetry/foxglove_server.hpp"
#include "autopilot/sim/site.hpp"
#include "fleet_link.hpp"
#include "viewers.hpp"
#include "web_console.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"
#include "autopilot/telemetry/mcap_export.hpp"
#include "autopilot/telemetry/replay_source.hpp"
#include "autopilot/telemetry/telemetry_task.hpp"
#include "operator_input.hpp"
#include "sensor_graph.hpp"
#include "task_table.hpp"
#include "version.hpp"

namespace autopilot::app {

using namespace autopilot::config;
using estimation::EstimationGraph;
using planning::MissionSummary;
using planning::NavigationGraph;
using planning::NavigationLaunch;
using telemetry::ReadRunInfo;
using telemetry::ReplaySource;

const char* ModeName(Mode mode) {
  switch (mode) {
    case Mode::kSim:
      return "sim";
    case Mode::kRun:
      return "run";
    case Mode::kReplay:
      return "replay";
  }
  return "?";
}

namespace {

const core::ChannelSpec& Spec(const char* name) { return ChannelSpecOf(name); }

// FNV-1a 64 of the bytes of a config file and of each file it overlays, as 16 hex digits ("" when
// one is unreadable).
std::string ConfigHash(const std::vector<std::string>& files) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const std::string& path : files) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "";
    char c = 0;
    while (in.get(c)) {
      h ^= static_cast<unsigned char>(c);
      h *= 1099511628211ULL;
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof(hex), "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

bool SameFile(const std::string& a, const std::string& b) {
  std::error_code ec;
  return std::filesystem::exists(a, ec) && std::filesystem::exists(b, ec) &&
         std::filesystem::equivalent(a, b, ec);
}

// A channel replay feeds from the log (an output of a row it does not run, the operator's
// input): each logged message published into it with its sample time and validity.
template <class T, class Channel>
void ReplayInto(ReplaySource* replay, Channel* channel, const char* name) {
  replay->AddInput(name, [channel](const void* data, int size) {
    T m;
    if (m.decode(data, 0, size) < 0) return false;
    const core::TimeUs sample_us = m.header.sample_time_us;
    const bool valid = m.header.valid;
    channel->Publish(sample_us, std::move(m), valid);
    return true;
  });
}

// The same into the latest-value channel `name`, registered here unless the process has it.
template <class T>
void ReplayInto(ReplaySource* replay, core::ChannelRegistry* reg, const char* name) {
  core::LatestChannel<T>* channel = reg->FindLatest<T>(name);
  if (channel == nullptr) channel = &reg->AddLatest<T>(Spec(name), telemetry::LcmEncoder<T>());
  ReplayInto<T>(replay, channel, name);
}

// The typed outputs of a replayed row (the drivers', the simulator's truth and script, the camera
// nodes'); the rest of what they wrote is statistics (forwarded as logged) or bytes and frames
// (never logged).
void ReplayOutput(const std::string& name, ReplaySource* replay, core::ChannelRegistry* reg) {
  if (name == kScan) ReplayInto<autopilot::scan_t>(replay, reg, kScan);
  if (name == kImu) ReplayInto<autopilot::imu_t>(replay, reg, kImu);
  if (name == kGnssFix) ReplayInto<autopilot::gnss_fix_t>(replay, reg, kGnssFix);
  if (name == kMegaState) ReplayInto<autopilot::mega_state_t>(replay, reg, kMegaState);
  if (name == kSimTruth) ReplayInto<autopilot::sim_truth_t>(replay, reg, kSimTruth);
  if (name == kControlCommand) ReplayInto<autopilot::drive_command_t>(replay, reg, kControlCommand);
  if (name == kRoadMatch) ReplayInto<autopilot::map_match_t>(replay, reg, kRoadMatch);
  if (name == kRoadSegmentation)
    ReplayInto<autopilot::road_segmentation_t>(replay, reg, kRoadSegmentation);
  if (name == kVisualOdometry)
    ReplayInto<autopilot::lidar_odometry_t>(replay, reg, kVisualOdometry);
}

}  // namespace

struct Autopilot::Parts {
  LaunchOptions launch;
  AppConfig config;
  std::unique_ptr<core::Clock> clock;
  core::VirtualClock* virtual_clock = nullptr;
  std::unique_ptr<core::ChannelRegistry> registry;
  std::unique_ptr<core::Runner> runner;
  // Before the sink: destroyed after it (the sink's tap offers them every event). The web
  // console before its server, which calls it.
  std::unique_ptr<WebConsole> web_console;
  std::unique_ptr<telemetry::FoxgloveServer> web;
  std::unique_ptr<telemetry::FoxgloveServer> foxglove;
  std::unique_ptr<telemetry::LcmSink> sink;
  std::unique_ptr<telemetry::TelemetryTask> telemetry;
  std::unique_ptr<ReplaySource> replay;
  std::unique_ptr<SensorGraph> sensors;
  std::unique_ptr<EstimationGraph> estimation;
  std::unique_ptr<NavigationGraph> navigation;  // with a goal, or goals from the operator
  std::unique_ptr<FleetLink> fleet;             // [fleet]: after the navigation it drives
  std::vector<TaskRow> rows;                    // the table's rows this run runs
  bool launch_goals_from_lcm = false;
  // Simulated: `autopilot sim`, or a replay of its log (the simulator's rows are replayed).
  bool simulated = false;
  bool mission = false;  // a goal, or goals from the operator: the navigation rows run
  bool fleet_on = false;  // [fleet] enabled, not a replay (whose commands are the log's)
  const core::LatestChannel<autopilot::pose_estimate_t>* pose = nullptr;
  core::FifoChannel<autopilot::estop_t>* estops = nullptr;
  core::FifoChannel<autopilot::operator_command_t>* commands = nullptr;
  std::unique_ptr<OperatorInput> operator_input;
  core::LatestChannel<autopilot::drive_command_t>* control_command = nullptr;
  core::LatestChannel<autopilot::safety_status_t>* safety_status = nullptr;
  core::LatestChannel<autopilot::drive_command_t>* drive_command = nullptr;
  std::unique_ptr<safety::SupervisorNode> supervisor;
  std::unique_ptr<control::DriveGateNode> drive_gate;

  // Whether a row of the table runs in this launch (replay: the logged run's rows, the
  // live_only ones as stand-ins).
  bool RowRuns(const TaskRow& row) const {
    const bool replaying = launch.mode == Mode::kReplay;
    if (row.when.sim_only && !simulated) return false;
    if (row.when.mission && !mission) return false;
    // Navigation rows run with a mission; then the controller, not the script, drives.
    if (row.spec.name == kSimScriptTask && mission) return false;
    if (row.spec.name == kFleetTask) return fleet_on;
    if (row.spec.name == kCameraTask)
      return replaying ? !simulated && config.camera.frames()
                       : sensors && sensors->has_camera_driver();
    if (!row.when.configured) return true;
    if (replaying && row.spec.name == kVisualOdometryTask) return config.camera.visual_odometry;
    if (replaying && row.spec.name == kSegmentationTask) return config.camera.segmentation();
    return estimation && estimation->has_task(row.spec.name);
  }
};

Autopilot::Autopilot(std::unique_ptr<Parts> parts) : parts_(std::move(parts)) {}
Autopilot::~Autopilot() = default;

namespace {

// Replay re-runs the logged run: its goal, seed, site, start, mission timeout and duration come
// from its RUN_INFO where the command line does not give them.
LaunchOptions WithLoggedRun(LaunchOptions launch, std::string* logged_mode,
                            std::optional<autopilot::run_info_t>* logged) {
  const auto info = ReadRunInfo(launch.replay_log);
  if (!info) {
    std::fprintf(stderr, "autopilot: replay: %s has no RUN_INFO; the command line's options\n",
                 launch.replay_log.c_str());
    return launch;
  }
  *logged_mode = info->mode;
  *logged = info;
  if (launch.goal.empty() && !launch.goals_from_lcm) {
    launch.goal = info->goal;
    launch.goals_from_lcm = info->goals_from_lcm;
  }
  launch.seed = info->seed;
  if (launch.site_path.empty()) launch.site_path = info->site;
  if (launch.start_place.empty()) launch.start_place = info->start_place;
  if (launch.mission_timeout_s <= 0) launch.mission_timeout_s = info->mission_timeout_s;
  if (launch.duration_s <= 0) launch.duration_s = info->duration_s;
  return launch;
}

}  // namespace

core::StatusOr<std::unique_ptr<Autopilot>> Autopilot::Create(const LaunchOptions& launch_in) {
  auto p = std::make_unique<Parts>();
  std::string logged_mode;
  std::optional<autopilot::run_info_t> logged;
  const LaunchOptions launch =
      launch_in.mode == Mode::kReplay ? WithLoggedRun(launch_in, &logged_mode, &logged) : launch_in;
  p->launch = launch;
  const bool replay = launch.mode == Mode::kReplay;
  p->simulated = launch.mode == Mode::kSim || logged_mode == "sim";
  p->mission = !launch.goal.empty() || launch.goals_from_lcm;

  auto config = LoadAppConfig(launch.config_path, TaskSpecs());
  if (!config.ok()) return config.status();
  p->config = std::move(config).value();
  if (logged && logged->config_hash != ConfigHash(p->config.files)) {
    const std::string name = std::filesystem::path(launch.config_path).filename().string();
    std::fprintf(stderr,
                 "autopilot: replay: warning: %s is not the config of the logged run (%s, %s):"
                 " its outputs will differ\n",
                 name.c_str(), logged->config_name.c_str(), logged->config_hash.c_str());
  }
  if (launch.lcm_url) p->config.sink.lcm_url = *launch.lcm_url;
  if (launch.fleet_required && !p->config.fleet.enabled) {
    return core::InvalidArgumentError("--fleet " + launch.config_path +
                                      ": the file does not set fleet.enabled = true");
  }
  // The fleet's orders are the goals (a replay's are in its log).
  p->fleet_on = p->config.fleet.enabled && !replay;
  const bool served = launch.goals_from_lcm || p->fleet_on;
  p->mission = p->mission || p->fleet_on;
  p->config.sink.log_path = launch.log_path;
  if (replay && !launch.log_path.empty() && SameFile(launch.log_path, launch.replay_log)) {
    return core::InvalidArgumentError("--log " + launch.log_path + " is the log being replayed");
  }
  if (!launch.site_path.empty()) p->config.site_path = p->config.sim.site_path = launch.site_path;
  // A campaign's mission: its start, its obstacles and its GNSS outage.
  if (!launch.start_place.empty() && p->simulated) p->config.sim.start_place = launch.start_place;
  p->config.sim.placed_boxes = launch.placed_boxes;
  if (launch.mission_timeout_s > 0)
    p->config.navigation.mission_timeout_s = launch.mission_timeout_s;
  if (p->mission) p->config.sim.pedestrians_yield = p->config.navigation.sim_pedestrians_yield;
  p->config.sim.pedestrian_patience_s = p->config.navigation.sim_pedestrian_patience_s;
  p->launch_goals_from_lcm = served;
  if (launch.gnss_outage_from_s >= 0) {
    p->config.sim.gnss.faults.silent_from_s = launch.gnss_outage_from_s;
    p->config.sim.gnss.faults.silent_for_s = launch.gnss_outage_for_s;
  }
  if (p->simulated && !replay) sim::ApplyFault(launch.fault, &p->config.sim);
  AUTOPILOT_RETURN_IF_ERROR(p->config.telemetry.Validate());

  if (launch.mode == Mode::kRun) {
    auto steady = std::make_unique<core::SteadyClock>();
    p->registry = std::make_unique<core::ChannelRegistry>(*steady);
    p->runner = std::make_unique<core::RealtimeRunner>(*steady, p->registry.get());
    p->clock = std::move(steady);
  } else {
    auto virt = std::make_unique<core::VirtualClock>(0);
    p->virtual_clock = virt.get();
    p->registry = std::make_unique<core::ChannelRegistry>(*virt);
    auto runner = std::make_unique<core::VirtualRunner>(virt.get(), p->registry.get());
    runner->set_speed(launch.speed);
    p->runner = std::move(runner);
    p->clock = std::move(virt);
  }

  core::ChannelRegistry& reg = *p->registry;
  auto sink = telemetry::LcmSink::Create(p->config.sink);
  if (!sink.ok()) {
    return core::Status(sink.status().code(), sink.status().message() + " (telemetry.lcm_url in " +
                                                  launch.config_path + ", or --lcm-url)");
  }
  p->sink = std::move(sink).value();
  auto& run_info = reg.AddLatest<autopilot::run_info_t>(
      Spec(kRunInfo), telemetry::LcmEncoder<autopilot::run_info_t>());
  p->control_command = &reg.AddLatest<autopilot::drive_command_t>(
      Spec(kControlCommand), telemetry::LcmEncoder<autopilot::drive_command_t>());
  p->safety_status = &reg.AddLatest<autopilot::safety_status_t>(
      Spec(kSafetyStatus), telemetry::LcmEncoder<autopilot::safety_status_t>());
  p->drive_command = &reg.AddLatest<autopilot::drive_command_t>(
      Spec(kDriveCommand), telemetry::LcmEncoder<autopilot::drive_command_t>());
  p->telemetry = std::make_unique<telemetry::TelemetryTask>(p->config.telemetry, &reg,
                                                            p->runner.get(), p->sink.get());
  // The operator's e-stops and commands as received (after the devices' channels).
  const auto add_operator_channels = [&] {
    p->estops = &reg.AddFifo<autopilot::estop_t>(Spec(kEstopReceived), 64,
                                                 telemetry::LcmEncoder<autopilot::estop_t>());
    p->commands = &reg.AddFifo<autopilot::operator_command_t>(
        Spec(kOperatorCommandReceived), 64, telemetry::LcmEncoder<autopilot::operator_command_t>());
  };
  if (replay) {
    auto source = ReplaySource::Open(launch.replay_log, &reg);
    if (!source.ok()) return source.status();
    p->replay = std::move(source).value();
    // The rows replay does not run are played from the log into their typed channels, for the
    // rows downstream of them; the operator's input reaches the supervisor as it did.
    for (const TaskRow& row : TaskTable()) {
      if (!row.when.live_only || !p->RowRuns(row)) continue;
      for (const std::string& out : row.outputs)
        ReplayOutput(ChannelName(out), p->replay.get(), &reg);
    }
    add_operator_channels();
    ReplayInto<autopilot::estop_t>(p->replay.get(), p->estops, kEstopReceived);
    ReplayInto<autopilot::operator_command_t>(p->replay.get(), p->commands,
                                              kOperatorCommandReceived);
  } else {
    auto sensors =
        SensorGraph::Create(launch.mode == Mode::kSim, p->config,
                            static_cast<std::uint64_t>(launch.seed), launch.firmware_elf, *p->clock,
                            &reg, p->drive_command, p->control_command, p->safety_status);
    if (!sensors.ok()) return sensors.status();
    p->sensors = std::move(sensors).value();
    for (const auto& note : p->sensors->notes())
      std::fprintf(stderr, "autopilot: %s\n", note.c_str());
    add_operator_channels();
    if (!p->config.sink.lcm_url.empty()) {
      auto input = OperatorInput::Start(p->config.sink.lcm_url, *p->clock, p->estops, p->commands);
      if (!input.ok()) return input.status();
      p->operator_input = std::move(input).value();
    }
  }
  safety::SupervisorNodeChannels sc;
  for (const std::string& name : p->config.safety.required) {
    const core::ChannelBase* c = reg.Find(name);
    if (c == nullptr) {
      return core::InvalidArgumentError(p->config.path + ": safety.required names channel '" +
                                        name + "', which does not exist");
    }
    sc.required.push_back(c);
  }
  sc.mega_state = reg.FindLatest<autopilot::mega_state_t>(kMegaState);
  sc.gnss_fix = reg.FindLatest<autopilot::gnss_fix_t>(kGnssFix);
  sc.drive_command = p->drive_command;
  sc.estops = p->estops;
  sc.commands = p->commands;
  sc.status = p->safety_status;
  std::optional<safety::HmacKey> operator_key;
  if (!p->config.operator_key_file.empty()) {
    auto key = safety::HmacKey::LoadFile(p->config.operator_key_file);
    if (!key.ok()) {
      return core::InvalidArgumentError(p->config.path +
                                        ": safety.operator_key_file: " + key.status().message());
    }
    operator_key = std::move(key).value();
  }
  // The simulated operator's e-stop and signed resume (sim.events): under the configured key, or
  // a key of this run's own, drawn from the seed.
  if (p->sensors && p->simulated && p->config.sim.events.estop_at_s >= 0) {
    if (!operator_key) {
      std::mt19937_64 rng(static_cast<std::uint64_t>(launch.seed) * 0x9E3779B97F4A7C15ULL + 29);
      std::string hex;
      for (int i = 0; i < 4; ++i) {
        char word[17];
        std::snprintf(word, sizeof(word), "%016llx", static_cast<unsigned long long>(rng()));
        hex += word;
      }
      auto key = safety::HmacKey::FromHex(hex);
      if (!key.ok()) return key.status();
      operator_key = std::move(key).value();
    }
    p->sensors->SetSimOperator(p->estops, p->commands, operator_key);
  }
  std::optional<safety::CommandAuthenticator> authenticator;
  if (operator_key) {
    auto auth = safety::CommandAuthenticator::Create({}, *operator_key);
    if (!auth.ok()) return auth.status();
    authenticator.emplace(std::move(auth).value());
  }
  auto gate = control::DriveGateNode::Create(
      p->config.drive_gate, {p->control_command, p->safety_status, p->drive_command});
  if (!gate.ok()) return gate.status();
  p->drive_gate = std::move(gate).value();

  // UTC at the process clock's zero: the simulator's own; on the robot, the (NTP-synced) system
  // clock's offset from the steady clock now.
  core::TimeUs utc_at_zero_us = p->config.sim.gnss.utc_at_zero_us;
  if (launch.mode == Mode::kRun) {
    utc_at_zero_us = core::UnixNowUs() -
                     p->clock->NowUs();
  }
  auto estimation = EstimationGraph::Create(p->config, utc_at_zero_us, &reg);
  if (!estimation.ok()) return estimation.status();
  p->estimation = std::move(estimation).value();
  p->pose = p->estimation->pose();

  Parts* parts = p.get();
  if (p->mission) {
    NavigationLaunch nl;
    nl.goal = launch.goal;
    nl.goals_from_lcm = served;
    nl.report_png = launch.report_png;
    nl.simulate = launch.mode == Mode::kSim;
    nl.seed = static_cast<std::uint64_t>(launch.seed);
    nl.placed_boxes = launch.placed_boxes;
    nl.timeout_per_route_m_s = launch.timeout_per_route_m_s;
    // Where the robot starts, as a person tells it: the simulator's start place, or run --at.
    nl.start_place = p->simulated ? p->config.sim.start_place : launch.start_place;
    auto navigation = NavigationGraph::Create(p->config, nl, &reg, p->pose, p->control_command,
                                              [parts] { parts->runner->RequestStop(); });
    if (!navigation.ok()) return navigation.status();
    p->navigation = std::move(navigation).value();
  }
  sc.pose = p->pose;
  safety::SupervisorNodeHooks hooks;
  hooks.stopped_tasks = [parts] { return parts->runner->StoppedTasks(); };
  if (p->navigation) {
    hooks.on_goal = [parts](const std::string& goal) {
      parts->navigation->RequestGoal(goal);
      return "goal accepted: " + goal;
    };
    hooks.on_pose = [parts](const std::string& where) {
      parts->navigation->RequestPose(where);
      return "pose accepted: " + where;
    };
    hooks.on_cancel = [parts] {
      parts->navigation->RequestCancel();
      return std::string("cancel accepted");
    };
  }
  // A replay takes each command as received at its own time (its HMAC and counter are checked
  // again); live, the signature's window is on the wall clock.
  if (replay) hooks.wall_clock_us = [](std::int64_t command_time_us) { return command_time_us; };
  auto supervisor =
      safety::SupervisorNode::Create(p->config.supervisor, std::move(authenticator), sc, hooks);
  if (!supervisor.ok())
    return core::InvalidArgumentError(p->config.path + ": " + supervisor.status().message());
  p->supervisor = std::move(supervisor).value();
  if (p->fleet_on) {
    auto site = sim::LoadSite(p->config.site_path);
    if (!site.ok()) return site.status();
    auto fleet = StartFleet(p->config, site->name, p->navigation->routing(), reg, p->estops,
                            p->commands, operator_key);
    if (!fleet.ok()) return fleet.status();
    p->fleet = std::move(fleet).value();
  }
  // The rows of this run, checked as wiring before any starts.
  for (const TaskRow& row : TaskTable()) {
    if (!parts->RowRuns(row)) continue;
    TaskRow r = replay && row.when.live_only ? StandInRow(row) : row;
    const TaskOverride& o = parts->config.tasks.at(r.spec.name);
    r.spec.priority = o.priority;
    r.spec.cpu = o.cpu;
    p->rows.push_back(std::move(r));
  }
  if (replay) p->rows.push_back(ReplayRow());
  AUTOPILOT_RETURN_IF_ERROR(CheckWiring(p->rows, ExternalChannels()));
  for (const TaskRow& row : p->rows) {
    if (replay && row.when.live_only) continue;  // a stand-in forwards what is not typed here
    for (const std::string& out : row.outputs) {
      if (out.back() != '?' && reg.Find(out) == nullptr) {
        return core::InternalError("task table: " + row.spec.name + " writes " + out +
                                   ", which this run has not registered");
      }
    }
  }
  for (const TaskRow& row : p->rows) {
    const core::TaskSpec& spec = row.spec;
    core::TaskStep step;
    if (spec.name == kReplayTask) {
      const std::vector<std::string> operator_input = {kEstopReceived, kOperatorCommandReceived};
      step = [parts, operator_input](core::TaskContext& ctx) {
        parts->replay->Advance(ctx.now_us);
        parts->replay->Deliver(operator_input, ctx.now_us);
        if (parts->replay->finished(ctx.now_us)) parts->runner->RequestStop();
      };
    } else if (replay && row.when.live_only) {
      std::vector<std::string> outputs;
      for (const std::string& out : row.outputs) outputs.push_back(ChannelName(out));
      step = [parts, outputs](core::TaskContext& ctx) {
        parts->replay->Advance(ctx.now_us);
        parts->replay->Deliver(outputs, ctx.now_us);
      };
    } else if (spec.name == kDriveGateTask) {
      step = [parts](core::TaskContext& ctx) { parts->drive_gate->Step(ctx); };
    } else if (spec.name == kTelemetryTask) {
      step = [parts](core::TaskContext& ctx) { parts->telemetry->Step(ctx); };
    } else if (spec.name == kSafetyTask) {
      step = [parts](core::TaskContext& ctx) { parts->supervisor->Step(ctx); };
    } else if (spec.name == kFleetTask) {
      step = [parts](core::TaskContext& ctx) { parts->fleet->node->Step(ctx); };
    } else {
      if (parts->estimation) step = parts->estimation->StepFor(spec.name);
      if (!step && parts->navigation) step = parts->navigation->StepFor(spec.name);
      if (!step && parts->sensors) step = parts->sensors->StepFor(spec.name);
    }
    if (!step) return core::InternalError("task " + spec.name + " has no step in the wiring");
    AUTOPILOT_RETURN_IF_ERROR(p->runner->AddTask({spec, std::move(step)}));
  }

  // The viewers, once every channel they show is registered.
  if (launch.foxglove_port) {
    p->config.foxglove.enabled = *launch.foxglove_port >= 0;
    if (*launch.foxglove_port >= 0) p->config.foxglove.port = *launch.foxglove_port;
  }
  if (p->config.foxglove.enabled) {
    // Every logged LCM channel, and RUNTIME_STATS. A port in use is not fatal: the robot runs,
    // without its viewers.
    const std::vector<telemetry::FoxgloveChannel> channels = ViewerChannels();
    const telemetry::FoxgloveView::Options view = ViewOf(p->config.vehicle);
    // The operator's e-stop and signed commands from a client reach the channels LCM's operator
    // input fills, and the same checks (the supervisor verifies each command's HMAC). Not in
    // replay: its operator input is the log's.
    telemetry::FoxgloveClientInput input;
    if (!replay) {
      input = [parts](const std::string& topic, const Json::Value& m) -> std::string {
        return OperatorInputFromJson(topic, m, *parts->clock, parts->estops, parts->commands);
      };
    }
    auto server = telemetry::FoxgloveServer::Start(
        p->config.foxglove, channels, view, {std::move(input), nullptr, CameraViews(reg)});
    if (server.ok()) {
      p->foxglove = std::move(server).value();
      std::fprintf(stderr, "foxglove: %s\n", p->foxglove->url().c_str());
    } else {
      std::fprintf(stderr, "foxglove: not serving: %s (foxglove.port in %s, or --foxglove-port)\n",
                   server.status().message().c_str(), launch.config_path.c_str());
    }
  }

  if (launch.serve_web) p->config.web.enabled = true;
  if (launch.web_port) {
    p->config.web.enabled = *launch.web_port >= 0;
    if (*launch.web_port >= 0) p->config.web.port = *launch.web_port;
  }
  if (p->config.web.enabled && !replay) {
    auto web = StartWeb(p->config, *p->clock, p->estops, p->commands);
    if (!web.ok()) return web.status();
    p->web_console = std::move(web->console);
    p->web = std::move(web->server);
  }
  if (p->foxglove || p->web) {
    p->sink->SetTap([parts = p.get()](const std::string& channel, core::TimeUs t,
                                      const std::vector<std::uint8_t>& data) {
      if (parts->foxglove) parts->foxglove->Offer(channel, t, data);
      if (parts->web) parts->web->Offer(channel, t, data);
    });
  }

  autopilot::run_info_t info{};
  info.version = kVersion;
  info.mode = ModeName(launch.mode);
  info.seed = launch.seed;
  info.config_name = std::filesystem::path(launch.config_path).filename().string();
  info.config_hash = ConfigHash(p->config.files);
  info.clock = launch.mode == Mode::kRun ? "steady" : "virtual";
  info.goal = launch.goal;
  info.goals_from_lcm = served;
  info.site = launch.site_path;
  info.start_place = launch.start_place;
  info.mission_timeout_s = p->config.navigation.mission_timeout_s;
  info.duration_s = launch.duration_s;
  run_info.Publish(p->clock->NowUs(), info);
  return std::unique_ptr<Autopilot>(new Autopilot(std::move(p)));
}

RunSummary Autopilot::Run() {
  Parts& p = *parts_;
  const auto wall_start = std::chrono::steady_clock::now();
  p.runner->Run(core::FromSeconds(p.launch.duration_s));
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  // Tasks have stopped (a signal stopped the drive gate first). The last command is zero, then
  // the log gets the final statistics and is closed.
  p.drive_gate->PublishZero(p.clock->NowUs(), "stopped");
  const core::TimeUs now = p.clock->NowUs();
  p.telemetry->Flush(now);
  p.sink->Close();
  if (!p.launch.mcap_path.empty() && !p.launch.log_path.empty()) {
    telemetry::McapExportOptions mo;
    mo.view = ViewOf(p.config.vehicle);
    auto mcap = telemetry::ExportMcap(p.launch.log_path, p.launch.mcap_path, mo);
    if (mcap.ok()) {
      std::fprintf(stderr, "mcap: %s, %llu messages (%llu in Foxglove's schemas)\n",
                   p.launch.mcap_path.c_str(), static_cast<unsigned long long>(mcap->events),
                   static_cast<unsigned long long>(mcap->foxglove));
    } else {
      std::fprintf(stderr, "mcap: not written: %s\n", mcap.status().message().c_str());
    }
  }
  if (p.fleet) p.fleet->Close();  // connection OFFLINE, its counters on stderr
  ReportViewers(p.web_console.get(), p.foxglove.get());
  if (p.replay) {
    const double span_s = core::ToSeconds(p.replay->log_span_us());
    std::printf("replay: %s, %.3f s of log in %.2f s wall (%.1fx real time)\n",
                p.launch.replay_log.c_str(), span_s, wall_s, wall_s > 0 ? span_s / wall_s : 0.0);
    for (const auto& [name, s] : p.replay->summary()) {
      std::printf("  %-20s %8lld events %10lld bytes  %s", name.c_str(),
                  static_cast<long long>(s.events), static_cast<long long>(s.bytes),
                  s.decoded      ? "decoded (input)"
                  : s.recomputed ? "recomputed"
                                 : "forwarded");
      if (s.undecodable > 0)
        std::printf(", %lld undecodable", static_cast<long long>(s.undecodable));
      std::printf("\n");
    }
  }
  RunSummary summary;
  if (p.navigation) {
    const MissionSummary m = p.navigation->Finish(now);
    if (!p.launch_goals_from_lcm) summary.mission = m;  // served missions printed their lines
  }
  summary.virtual_end_us = now;
  summary.encoded = p.telemetry->encoded();
  summary.logged = p.sink->counters().logged;
  for (std::size_t i = 0; i < p.runner->specs().size(); ++i)
    summary.tasks.emplace_back(p.runner->specs()[i], p.runner->Stats(i));
  return summary;
}

Json::Value TaskTimesJson(const RunSummary& summary) {
  auto percentiles = [](const core::Percentiles& q) {
    Json::Value v(Json::objectValue);
    v["p50"] = static_cast<Json::Int64>(q.p50);
    v["p99"] = static_cast<Json::Int64>(q.p99);
    v["max"] = static_cast<Json::Int64>(q.max);
    return v;
  };
  Json::Value out(Json::objectValue);
  for (const auto& [spec, s] : summary.tasks) {
    Json::Value t(Json::objectValue);
    t["budget_us"] = static_cast<Json::Int64>(spec.budget_us);
    t["activations"] = static_cast<Json::Int64>(s.activations);
    t["overruns"] = static_cast<Json::Int64>(s.overruns);
    t["missed_deadlines"] = static_cast<Json::Int64>(s.missed_deadlines);
    t["exec_us"] = percentiles(s.exec_us);
    t["cpu_us"] = percentiles(s.host_cpu_us);
    t["wall_us"] = percentiles(s.host_wall_us);
    t["cpu_s"] = s.host_cpu_s;
    out[spec.name] = t;
  }
  return out;
}

void Autopilot::RequestStop() {
  Parts& p = *parts_;
  // 1. The drive gate, on its own thread, commands zero from its next step on. Wait (bounded)
  //    for that zero, so the vehicle's link task sends it before anything stops.
  const auto before = p.drive_command->Latest();
  const std::int64_t seq_before = before ? before->header.seq : -1;
  p.drive_gate->Stop();
  if (started()) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
    while (std::chrono::steady_clock::now() < give_up) {
      const auto latest = p.drive_command->Latest();
      if (latest && latest->header.seq > seq_before && !latest->payload.enabled) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  // 2. Then every task.
  p.runner->RequestStop();
}

std::vector<std::string> Autopilot::StartupWarnings() const {
  if (auto* rt = dynamic_cast<const core::RealtimeRunner*>(parts_->runner.get()))
    return rt->scheduling_warnings();
  return {};
}

const std::vector<TaskRow>& Autopilot::tasks() const { return parts_->rows; }

bool Autopilot::started() const { return parts_->runner->start_time_us() >= 0; }

core::Status Autopilot::CheckAlive() const { return parts_->runner->CheckAlive(); }

}  // namespace autopilot::app
