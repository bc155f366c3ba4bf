#pragma once
// The robot in two tables: every task (rate or trigger, budget, priority, CPU) and every
// channel (type, nominal rate, logged). Reading these is reading the robot.

#include <string>
#include <vector>

#include "autopilot/config/channels.hpp"
#include "autopilot/core/channel.hpp"
#include "autopilot/core/task.hpp"

namespace autopilot::app {

// Where a row runs, as named flags; all false: in every mode, always.
struct RunsWhen {
  bool sim_only = false;    // only in `autopilot sim` (and, as stand-ins, a replay of its log)
  bool live_only = false;   // not run in replay: it needs the devices (or their simulation, or
                            // camera frames, which are not logged); replay plays its logged
                            // outputs instead, through a stand-in with its rate and priority
  bool mission = false;     // only with a mission (--goal, --campaign, --goals-from-lcm)
  bool configured = false;  // only when its option is on (map matching; the camera rows:
                            // depth, visual_odometry, road_edges)
};

// One row of the robot: its task (rate or trigger, budget, priority, CPU), where it runs, the
// channels it reads and writes ("NAME?": read when present, e.g. a camera layer), and what it
// does, in one line. Start-up checks the rows that run (CheckWiring).
struct TaskRow {
  core::TaskSpec spec;
  RunsWhen when;
  std::vector<std::string> inputs;
  std::vector<std::string> outputs;
  std::string what;
};
const std::vector<TaskRow>& TaskTable();
std::vector<core::TaskSpec> TaskSpecs();  // all rows, for the config's [tasks.*]
// The extra row of `autopilot replay`: reads the log in 1 ms steps of the virtual clock.
const TaskRow& ReplayRow();
// A live_only row's stand-in in replay: its name, priority and rate (a trigger: every 1 ms),
// no inputs, the same outputs, delivered from the log.
TaskRow StandInRow(const TaskRow& row);
// Channels published outside any task: RUN_INFO at start-up, the operator's e-stop and commands
// (the LCM listener's thread).
const std::vector<std::string>& ExternalChannels();

// The rows that run, checked as wiring: every input a row requires has a publisher among them
// (or is external), and no channel has two writers. InvalidArgument naming the first fault.
core::Status CheckWiring(const std::vector<TaskRow>& rows,
                         const std::vector<std::string>& external);

// `autopilot tasks`: the rows as a table (name, rate or trigger, budget, priority, CPU,
// inputs -> outputs).
std::string FormatTaskTable(const std::vector<TaskRow>& rows);
// A row's input or output without its "?" (optional) mark: the channel's name.
std::string ChannelName(const std::string& entry);

}  // namespace autopilot::app
