// Wake-up lateness of a 100 Hz task on the steady clock (RealtimeRunner), alone and while two
// other tasks load both cores. Prints p50/p99/max per scenario; not a test: figures depend on
// the machine. Usage: wakeup_bench [seconds per scenario = 10] [priority of the 100 Hz task = 0]

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "autopilot/core/runner.hpp"

namespace {

using autopilot::core::DurationUs;
using autopilot::core::PeriodFromRateUs;
using autopilot::core::RealtimeRunner;
using autopilot::core::SteadyClock;
using autopilot::core::TaskContext;
using autopilot::core::TaskSpec;
using autopilot::core::TaskStatsSnapshot;

void BusyFor(const SteadyClock& clock, DurationUs us) {
  const auto until = clock.NowUs() + us;
  while (clock.NowUs() < until) {
  }
}

TaskStatsSnapshot RunScenario(const char* name, double seconds, int load_tasks, int priority) {
  SteadyClock clock;
  autopilot::core::ChannelRegistry registry(clock);
  RealtimeRunner runner(clock, &registry);
  TaskSpec probe{"probe_100hz", PeriodFromRateUs(100.0), "", 1'000, priority, -1};
  (void)runner.AddTask({probe, [](TaskContext&) {}});
  for (int i = 0; i < load_tasks; ++i) {
    // Each load task keeps a core ~95 % busy: 9.5 ms of spinning every 10 ms.
    TaskSpec load{"load_" + std::to_string(i), PeriodFromRateUs(100.0), "", 20'000, 0, -1};
    (void)runner.AddTask({load, [&clock](TaskContext&) { BusyFor(clock, 9'500); }});
  }
  runner.Run(static_cast<DurationUs>(seconds * 1e6));
  for (const auto& w : runner.scheduling_warnings()) std::printf("  warning: %s\n", w.c_str());
  const TaskStatsSnapshot s = runner.Stats(0);
  std::printf("%-28s activations %6lld  lateness us p50 %5lld p99 %6lld max %6lld  missed %lld\n",
              name, static_cast<long long>(s.activations),
              static_cast<long long>(s.lateness_us.p50), static_cast<long long>(s.lateness_us.p99),
              static_cast<long long>(s.lateness_us.max),
              static_cast<long long>(s.missed_deadlines));
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  const int priority = argc > 2 ? std::atoi(argv[2]) : 0;
  std::printf(
      "wakeup_bench: 100 Hz task on the steady clock, %.0f s per scenario, %u hardware threads, "
      "probe priority %d (%s)\n",
      seconds, std::thread::hardware_concurrency(), priority,
      priority > 0 ? "SCHED_FIFO" : "SCHED_OTHER");
  const TaskStatsSnapshot alone = RunScenario("alone", seconds, 0, priority);
  const TaskStatsSnapshot loaded =
      RunScenario("two load tasks on both cores", seconds, 2, priority);
  const auto ratio = [](std::int64_t a, std::int64_t b) {
    return b > 0 ? static_cast<double>(a) / static_cast<double>(b) : 0.0;
  };
  std::printf("loaded / alone: p50 x%.2f  p99 x%.2f  max x%.2f\n",
              ratio(loaded.lateness_us.p50, alone.lateness_us.p50),
              ratio(loaded.lateness_us.p99, alone.lateness_us.p99),
              ratio(loaded.lateness_us.max, alone.lateness_us.max));
  return 0;
}
