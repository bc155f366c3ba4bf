#pragma once
// One row of the task table and the statistics the runner keeps for it.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "autopilot/core/histogram.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::core {

struct TaskSpec {
  std::string name;             // unique, snake_case
  DurationUs period_us = 0;     // > 0: released every period on an absolute grid
  std::string trigger_channel;  // else: released by each publish to this channel
  DurationUs budget_us = 0;     // execution-time budget per activation, > 0
  int priority = 0;             // SCHED_FIFO priority 1..99 on the robot; 0 = normal scheduling
  int cpu = -1;                 // CPU to pin the thread to; -1 = any

  bool periodic() const { return period_us > 0; }
  // Names the first thing wrong: no name, neither or both of period and trigger, budget <= 0...
  Status Validate() const;
};

// What a step sees of its activation.
struct TaskContext {
  TimeUs now_us = 0;            // clock at the start of the step
  TimeUs release_us = 0;        // when this activation was due
  std::int64_t activation = 0;  // 0, 1, 2, ...
  // On the virtual clock a step takes no time unless it says how long it models itself to take:
  // set this to charge the activation (overruns and skipped periods follow from it). Ignored on
  // the steady clock, where the real execution time is measured.
  DurationUs simulated_cost_us = 0;
};

using TaskStep = std::function<void(TaskContext&)>;

struct Task {
  TaskSpec spec;
  TaskStep step;
};

struct TaskStatsSnapshot {
  std::int64_t activations = 0;
  std::int64_t overruns = 0;          // execution time > budget
  std::int64_t missed_deadlines = 0;  // releases skipped because an activation ran past them
  Percentiles exec_us;
  Percentiles lateness_us;  // start of the step - release time
  double host_cpu_s = 0.0;  // CPU time of this machine's thread in the steps, all of them
  // Per activation on this machine, whatever the clock: the step's thread CPU time and its
  // wall time (the CPU time plus whatever preempted it). On the steady clock exec_us is the
  // wall time; on the virtual clock exec_us is what the step says it models, and these are
  // what the simulation's host really spent.
  Percentiles host_cpu_us;
  Percentiles host_wall_us;
};

// Counters of one task, written by the task's thread, read by telemetry.
class TaskStats {
 public:
  void RecordActivation(DurationUs lateness_us, DurationUs exec_us, bool overrun) {
    lateness_.Record(lateness_us);
    exec_.Record(exec_us);
    if (overrun) overruns_.fetch_add(1, std::memory_order_relaxed);
    activations_.fetch_add(1, std::memory_order_relaxed);
  }
  void RecordMissed(std::int64_t n) { missed_.fetch_add(n, std::memory_order_relaxed); }
  void RecordHost(std::int64_t cpu_ns, DurationUs wall_us) {
    host_cpu_ns_.fetch_add(cpu_ns, std::memory_order_relaxed);
    host_cpu_.Record(cpu_ns / 1000);
    host_wall_.Record(wall_us);
  }
  TaskStatsSnapshot Snapshot() const {
    TaskStatsSnapshot s;
    s.activations = activations_.load(std::memory_order_relaxed);
    s.overruns = overruns_.load(std::memory_order_relaxed);
    s.missed_deadlines = missed_.load(std::memory_order_relaxed);
    s.exec_us = exec_.Snapshot();
    s.lateness_us = lateness_.Snapshot();
    s.host_cpu_s = static_cast<double>(host_cpu_ns_.load(std::memory_order_relaxed)) * 1e-9;
    s.host_cpu_us = host_cpu_.Snapshot();
    s.host_wall_us = host_wall_.Snapshot();
    return s;
  }

 private:
  DurationHistogram exec_;
  DurationHistogram lateness_;
  DurationHistogram host_cpu_;
  DurationHistogram host_wall_;
  std::atomic<std::int64_t> activations_{0};
  std::atomic<std::int64_t> overruns_{0};
  std::atomic<std::int64_t> missed_{0};
  std::atomic<std::int64_t> host_cpu_ns_{0};
};

}  // namespace autopilot::core
