#pragma once
// The runner: executes the task table on a clock.
//
// Periodic tasks are released on an absolute grid start + k * period, so the rate never drifts
// whatever each activation costs. An activation that runs past the next release skips the
// releases it covered (counted as missed deadlines) and the task resumes on the grid; other
// tasks are not delayed. Trigger tasks are released by each publish on their channel (publishes
// that arrive during an activation coalesce into one more activation).
//
// Two implementations of one interface:
//  - RealtimeRunner: the robot. One thread per task on the steady clock, sleeping until absolute
//    deadlines, SCHED_FIFO priority and CPU pinning when the process may set them.
//  - VirtualRunner: simulation and replay. One thread steps every release in time order on a
//    VirtualClock; it never sleeps on it (only paces against the steady clock when speed > 0).
//    Ties are broken by priority (higher first), then by table order: the same table and inputs
//    give the same sequence of steps.
// Thread-safety: AddTask before Start; Stats, CheckAlive and RequestStop from any thread.

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::core {

class Runner {
 public:
  virtual ~Runner();

  // Fails on an invalid spec, a duplicate name, or a trigger channel the registry lacks.
  Status AddTask(Task task);
  const std::vector<TaskSpec>& specs() const { return specs_; }
  TaskStatsSnapshot Stats(std::size_t index) const { return stats_[index]->Snapshot(); }
  TimeUs start_time_us() const { return start_time_us_.load(std::memory_order_acquire); }

  // Runs the table until `duration_us` has passed on the runner's clock (<= 0: until
  // RequestStop). Returns when every task has stopped; the current activations complete first.
  // A runner runs once.
  virtual void Run(DurationUs duration_us) = 0;
  // Asks Run() to return; safe from a signal-watching thread. Sticky: a stop requested before
  // Run makes Run return at once.
  virtual void RequestStop() = 0;

  // OK while every task is alive: no activation has run longer than `hang_after_us` (default:
  // max(10 budgets, 1 s)) and every periodic task has completed an activation within
  // max(10 periods, 1 s). The reason names the first task that is not.
  Status CheckAlive() const;
  // The names of the tasks CheckAlive finds not alive, in table order (empty before Run).
  std::vector<std::string> StoppedTasks() const;

 protected:
  Runner(const Clock& clock, ChannelRegistry* registry);

  struct Slot;  // one task with its bookkeeping (runner.cpp)
  // Why task i is not alive at `now` ("" when it is).
  std::string NotAliveReason(std::size_t i, TimeUs start, TimeUs now) const;
  // A publish on the trigger channel of task `index`, from the publisher's thread.
  virtual void OnTrigger(std::size_t index) = 0;
  const Clock& clock_;
  ChannelRegistry* const registry_;
  std::vector<TaskSpec> specs_;
  std::vector<std::unique_ptr<TaskStats>> stats_;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::atomic<TimeUs> start_time_us_{-1};

  // Runs one activation: measures on `measure` (steady for the robot, the virtual clock in
  // simulation), records the statistics, returns the execution time to charge.
  DurationUs Activate(std::size_t index, TimeUs release_us, TimeUs start_us, const Clock& measure);
};

class RealtimeRunner final : public Runner {
 public:
  RealtimeRunner(const SteadyClock& clock, ChannelRegistry* registry);
  ~RealtimeRunner() override;
  void Run(DurationUs duration_us) override;
  void RequestStop() override;
  // Scheduling warnings collected at start ("task ekf: SCHED_FIFO 40 refused: ..."): the robot
  // service must run with CAP_SYS_NICE; a developer machine usually cannot.
  std::vector<std::string> scheduling_warnings() const;

 private:
  void OnTrigger(std::size_t index) override;
  void ApplyScheduling(std::size_t index);
  void TaskThread(std::size_t index, TimeUs start_us);
  class Impl;
  std::unique_ptr<Impl> impl_;
};

class VirtualRunner final : public Runner {
 public:
  VirtualRunner(VirtualClock* clock, ChannelRegistry* registry);
  ~VirtualRunner() override;
  // speed: 0 = as fast as possible; 1 = real time; 2 = twice real time...
  void set_speed(double speed) { speed_ = speed; }
  void Run(DurationUs duration_us) override;
  void RequestStop() override { stop_.store(true, std::memory_order_release); }

 private:
  // Publishes to trigger channels must come from steps (this runner's one thread); a publish
  // while the runner is not running releases nothing.
  void OnTrigger(std::size_t index) override;
  class Impl;
  VirtualClock* const vclock_;
  double speed_ = 0.0;
  std::atomic<bool> stop_{false};
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::core
