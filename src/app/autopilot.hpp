#pragma once
// The autopilot process: the clock, the channel registry, the runner and the tasks of the
// task table, wired together for one mode (sim, run or replay).
// Thread-safety: Create and Run from main; RequestStop from the signal watcher.

#include <json/value.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/planning/navigation_graph.hpp"
#include "autopilot/sim/world.hpp"
#include "task_table.hpp"

namespace autopilot::app {

enum class Mode { kSim, kRun, kReplay };
const char* ModeName(Mode mode);

struct LaunchOptions {
  Mode mode = Mode::kSim;
  std::string config_path;
  double duration_s = 0.0;  // 0 = until a signal (replay: until the log ends)
  std::int64_t seed = 1;
  double speed = 1.0;  // virtual clock only: 0 = as fast as possible
  std::string log_path;
  std::string mcap_path;  // with log_path: the log as MCAP at exit
  std::optional<std::string> lcm_url;  // overrides the config's telemetry.lcm_url
  // Overrides [foxglove]: a port serves there (0: any free port), -1 serves nothing.
  std::optional<int> foxglove_port;
  std::optional<int> web_port;  // the same for [web]
  bool serve_web = false;       // --goals-from-web: [web] on whatever the config says
  bool fleet_required = false;  // --fleet F: F must enable [fleet]
  std::string replay_log;              // replay only
  std::string firmware_elf;            // sim only: run this Mega firmware in simavr
  std::string site_path;               // the site's site.toml, replacing the config's [site]
  // The delivery mission (navigation tasks run only with a goal): "lat,lon" or a place name.
  std::string goal;
  std::string report_png;  // mission report picture
  // Navigation runs and waits for the operator's goals (authenticated OPERATOR_COMMAND `goal`),
  // one mission after another, instead of a --goal; the run does not end with a mission.
  bool goals_from_lcm = false;
  // The start place (sim: where the car is put; run --at: where it stands); then, sim only, for
  // campaigns: boxes on the route, one GNSS outage.
  std::string start_place;
  std::vector<sim::PlacedBox> placed_boxes;
  double gnss_outage_from_s = -1.0;
  double gnss_outage_for_s = 0.0;
  double mission_timeout_s = 0.0;  // > 0 replaces navigation.mission_timeout_s
  double timeout_per_route_m_s = 0.0;  // NavigationLaunch::timeout_per_route_m_s
  // Sim only: a proving-ground fault (its devices' faults and scripted events; a parked car
  // goes in placed_boxes).
  sim::FaultSchedule fault;
};

struct RunSummary {
  core::TimeUs virtual_end_us = 0;
  std::int64_t encoded = 0;                         // messages telemetry encoded
  std::int64_t logged = 0;                          // events written to the log
  std::optional<planning::MissionSummary> mission;  // with a goal
  // Each task's row and statistics, table order (TaskTimesJson).
  std::vector<std::pair<core::TaskSpec, core::TaskStatsSnapshot>> tasks;
};

// The tasks' timing as JSON, for a person or a script checking budgets: per task its budget,
// activations, overruns and missed deadlines, exec_us (measured on the steady clock; what the
// step models on the virtual clock) and this host's cpu_us and wall_us per activation, each
// {p50, p99, max}, and cpu_s in all.
Json::Value TaskTimesJson(const RunSummary& summary);

class Autopilot {
 public:
  static core::StatusOr<std::unique_ptr<Autopilot>> Create(const LaunchOptions& options);
  ~Autopilot();

  // Runs until the duration, a RequestStop or the replay's end; then the last drive command
  // (zero), the final statistics and the log are written.
  RunSummary Run();
  // Stops in order: the drive gate commands zero (waited for, at most 200 ms), then every task.
  // Sticky and idempotent; callable before Run (Run then returns at once).
  void RequestStop();
  bool started() const;
  // The task table's rows this run runs, as configured (priority, CPU) and checked.
  const std::vector<TaskRow>& tasks() const;
  core::Status CheckAlive() const;
  // Scheduling requests the system refused (complete once started()).
  std::vector<std::string> StartupWarnings() const;

 private:
  struct Parts;
  explicit Autopilot(std::unique_ptr<Parts> parts);
  std::unique_ptr<Parts> parts_;
};

}  // namespace autopilot::app
