#include "autopilot/core/runner.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <ctime>
#include <thread>
#include <tuple>
#include <vector>

namespace autopilot::core {
namespace {

TaskSpec Periodic(const std::string& name, double rate_hz, DurationUs budget_us, int priority = 0) {
  TaskSpec s;
  s.name = name;
  s.period_us = PeriodFromRateUs(rate_hz);
  s.budget_us = budget_us;
  s.priority = priority;
  return s;
}

TEST(VirtualRunnerTest, RatesHoldOverOneHundredThousandPeriodsWithZeroDrift) {
  VirtualClock clock(1'000'000);
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  // 100 Hz, 7 Hz (a period that does not divide a second) and 50 Hz side by side.
  const std::vector<double> rates = {100.0, 7.0, 50.0};
  std::vector<std::int64_t> count(rates.size(), 0);
  std::vector<std::int64_t> off_grid(rates.size(), 0);
  for (std::size_t i = 0; i < rates.size(); ++i) {
    const DurationUs period = PeriodFromRateUs(rates[i]);
    ASSERT_TRUE(runner
                    .AddTask({Periodic("t" + std::to_string(i), rates[i], period),
                              [&, i, period](TaskContext& ctx) {
                                // Activation k is released exactly at start + k * period.
                                if (ctx.release_us != 1'000'000 + ctx.activation * period ||
                                    ctx.now_us != ctx.release_us) {
                                  ++off_grid[i];
                                }
                                ++count[i];
                                // Each activation costs up to just under a period: a runner that
                                // scheduled "period after the last finish" would drift here.
                                ctx.simulated_cost_us = (ctx.activation * 7919) % period;
                              }})
                    .ok());
  }
  const DurationUs duration = 100'000 * PeriodFromRateUs(100.0);  // 10^5 periods of the 100 Hz task
  runner.Run(duration);
  EXPECT_EQ(count[0], 100'000);
  EXPECT_EQ(count[1], (duration + PeriodFromRateUs(7.0) - 1) / PeriodFromRateUs(7.0));
  EXPECT_EQ(count[2], 50'000);
  for (std::size_t i = 0; i < rates.size(); ++i) {
    EXPECT_EQ(off_grid[i], 0) << "task " << i;
    const TaskStatsSnapshot s = runner.Stats(i);
    EXPECT_EQ(s.activations, count[i]);
    EXPECT_EQ(s.overruns, 0);
    EXPECT_EQ(s.missed_deadlines, 0);
    EXPECT_EQ(s.lateness_us.max, 0);
  }
  EXPECT_EQ(clock.NowUs(), 1'000'000 + duration);
}

TEST(VirtualRunnerTest, OverBudgetTaskIsCountedAndDoesNotDelayOthers) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  // The slow task (100 Hz, budget 2 ms) models 25 ms per activation: every activation overruns
  // and covers two further releases, so it runs at t = 0, 30, 60... ms.
  std::vector<TimeUs> slow_starts;
  ASSERT_TRUE(runner
                  .AddTask({Periodic("slow", 100.0, 2'000, 90),
                            [&](TaskContext& ctx) {
                              slow_starts.push_back(ctx.now_us);
                              ctx.simulated_cost_us = 25'000;
                            }})
                  .ok());
  std::int64_t fast_off_grid = 0;
  std::int64_t fast_count = 0;
  ASSERT_TRUE(runner
                  .AddTask({Periodic("fast", 100.0, 2'000, 10),
                            [&](TaskContext& ctx) {
                              if (ctx.now_us != ctx.activation * 10'000) ++fast_off_grid;
                              ++fast_count;
                              ctx.simulated_cost_us = 1'000;
                            }})
                  .ok());
  runner.Run(3 * kUsPerSecond);

  const TaskStatsSnapshot slow = runner.Stats(0);
  EXPECT_EQ(slow.activations, 100);  // 3 s / 30 ms
  EXPECT_EQ(slow.overruns, 100);
  EXPECT_EQ(slow.missed_deadlines, 200);
  EXPECT_EQ(slow.exec_us.max, 25'000);
  ASSERT_GE(slow_starts.size(), 3u);
  EXPECT_EQ(slow_starts[1], 30'000);  // back on the 10 ms grid, no drift
  EXPECT_EQ(slow_starts[2], 60'000);

  const TaskStatsSnapshot fast = runner.Stats(1);
  EXPECT_EQ(fast_count, 300);
  EXPECT_EQ(fast_off_grid, 0);
  EXPECT_EQ(fast.overruns, 0);
  EXPECT_EQ(fast.missed_deadlines, 0);
  EXPECT_EQ(fast.lateness_us.max, 0);
}

// On the virtual clock the step's modelled cost is its exec time; what the host really spent
// is measured beside it: a step that computes for ~2 ms of CPU and one that sleeps ~3 ms.
TEST(VirtualRunnerTest, HostCpuAndWallPerActivationAreMeasuredBesideTheModel) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  auto spin_cpu_us = [](std::int64_t us) {
    timespec start{}, now{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &start);
    do {
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now);
    } while ((now.tv_sec - start.tv_sec) * 1'000'000 + (now.tv_nsec - start.tv_nsec) / 1000 < us);
  };
  ASSERT_TRUE(runner
                  .AddTask({Periodic("busy", 10.0, 50'000),
                            [&](TaskContext& ctx) {
                              spin_cpu_us(2'000);
                              ctx.simulated_cost_us = 100;
                            }})
                  .ok());
  ASSERT_TRUE(runner
                  .AddTask({Periodic("sleepy", 10.0, 50'000),
                            [](TaskContext&) {
                              std::this_thread::sleep_for(std::chrono::milliseconds(3));
                            }})
                  .ok());
  runner.Run(kUsPerSecond);
  const TaskStatsSnapshot busy = runner.Stats(0), sleepy = runner.Stats(1);
  ASSERT_EQ(busy.activations, 10);
  EXPECT_EQ(busy.exec_us.max, 100);  // the model
  EXPECT_EQ(busy.host_cpu_us.count, 10);
  EXPECT_GE(busy.host_cpu_us.p50, 2'000);
  EXPECT_GE(busy.host_wall_us.p50, busy.host_cpu_us.p50 - 100);  // wall >= cpu (bucket edges)
  EXPECT_NEAR(busy.host_cpu_s, 0.02, 0.02);
  EXPECT_EQ(sleepy.exec_us.max, 0);
  EXPECT_GE(sleepy.host_wall_us.p50, 3'000);
  EXPECT_LT(sleepy.host_cpu_us.p50, 1'000);  // asleep: no CPU
}

TEST(VirtualRunnerTest, MissedDeadlinesAtTheBoundary) {
  // Finishing exactly at the next release misses nothing; one microsecond later skips it.
  for (const auto& [cost, missed, activations] :
       std::vector<std::tuple<DurationUs, std::int64_t, std::int64_t>>{
           {10'000, 0, 10}, {10'001, 5, 5}, {20'000, 5, 5}, {20'001, 8, 4}}) {
    VirtualClock clock;
    ChannelRegistry registry(clock);
    VirtualRunner runner(&clock, &registry);
    ASSERT_TRUE(runner
                    .AddTask({Periodic("t", 100.0, 10'000),
                              [c = cost](TaskContext& ctx) { ctx.simulated_cost_us = c; }})
                    .ok());
    runner.Run(100'000);
    const TaskStatsSnapshot s = runner.Stats(0);
    EXPECT_EQ(s.activations, activations) << "cost " << cost;
    EXPECT_EQ(s.missed_deadlines, missed) << "cost " << cost;
    EXPECT_EQ(s.overruns, cost > 10'000 ? activations : 0) << "cost " << cost;
  }
}

TEST(VirtualRunnerTest, BusyTriggerTaskCoalescesAndReportsLateness) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  auto& events = registry.AddFifo<int>({"EVENTS", "int", 100.0, false}, 64);
  VirtualRunner runner(&clock, &registry);
  ASSERT_TRUE(runner
                  .AddTask({Periodic("source", 100.0, 100),
                            [&](TaskContext& ctx) {
                              events.Publish(ctx.now_us, static_cast<int>(ctx.activation));
                            }})
                  .ok());
  TaskSpec sink;
  sink.name = "sink";
  sink.trigger_channel = "EVENTS";
  sink.budget_us = 30'000;
  int drained = 0;
  ASSERT_TRUE(runner
                  .AddTask({sink,
                            [&](TaskContext& ctx) {
                              while (events.Pop()) ++drained;
                              ctx.simulated_cost_us = 25'000;  // busy for 2.5 source periods
                            }})
                  .ok());
  runner.Run(kUsPerSecond);
  const TaskStatsSnapshot s = runner.Stats(1);
  // Runs at 0, 25, 50... ms: each activation drains what arrived while it was busy.
  EXPECT_EQ(s.activations, 40);
  EXPECT_EQ(drained + static_cast<int>(events.size()), 100);  // the last ones wait for 1 s
  EXPECT_EQ(events.counters().dropped, 0);
  // Released by the first publish it was busy for: at most 20 ms before it could run.
  EXPECT_EQ(s.lateness_us.max, 20'000);
}

TEST(VirtualRunnerTest, StopRequestedBeforeRunIsKept) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  int steps = 0;
  ASSERT_TRUE(runner.AddTask({Periodic("t", 100.0, 100), [&](TaskContext&) { ++steps; }}).ok());
  runner.RequestStop();
  runner.Run(kUsPerSecond);
  EXPECT_EQ(steps, 0);
}

TEST(VirtualRunnerDeathTest, TriggerFromAnotherThreadAborts) {
  EXPECT_DEATH(
      {
        VirtualClock clock;
        ChannelRegistry registry(clock);
        auto& ch = registry.AddLatest<int>({"E", "int", 0.0, false});
        VirtualRunner runner(&clock, &registry);
        TaskSpec t;
        t.name = "on_e";
        t.trigger_channel = "E";
        t.budget_us = 10;
        (void)runner.AddTask({t, [](TaskContext&) {}});
        (void)runner.AddTask({Periodic("p", 100.0, 100), [&](TaskContext&) {
                                std::thread([&] { ch.Publish(0, 1); }).join();
                              }});
        runner.Run(kUsPerSecond);
      },
      "outside the virtual runner's thread");
}

TEST(VirtualRunnerTest, TiesRunByPriorityThenTableOrder) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  std::vector<std::string> order;
  for (const auto& [name, prio] :
       std::vector<std::pair<std::string, int>>{{"a", 10}, {"b", 50}, {"c", 10}}) {
    ASSERT_TRUE(runner
                    .AddTask({Periodic(name, 10.0, 100, prio),
                              [&order, n = name](TaskContext&) { order.push_back(n); }})
                    .ok());
  }
  runner.Run(150'000);  // releases at 0 and 100 ms
  EXPECT_EQ(order, (std::vector<std::string>{"b", "a", "c", "b", "a", "c"}));
}

TEST(VirtualRunnerTest, TriggerTaskRunsOncePerPublishAtPublishTime) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  auto& scans = registry.AddFifo<int>({"SCAN", "int", 7.0, false}, 8);
  VirtualRunner runner(&clock, &registry);
  ASSERT_TRUE(runner
                  .AddTask({Periodic("driver", 7.0, 100),
                            [&](TaskContext& ctx) {
                              scans.Publish(ctx.now_us, static_cast<int>(ctx.activation));
                            }})
                  .ok());
  std::vector<std::pair<TimeUs, int>> seen;
  TaskSpec consumer;
  consumer.name = "icp";
  consumer.trigger_channel = "SCAN";
  consumer.budget_us = 1'000;
  ASSERT_TRUE(runner
                  .AddTask({consumer,
                            [&](TaskContext& ctx) {
                              while (auto m = scans.Pop())
                                seen.emplace_back(ctx.now_us - m->header.publish_time_us,
                                                  m->payload);
                            }})
                  .ok());
  runner.Run(kUsPerSecond);
  ASSERT_EQ(seen.size(), 8u);  // releases at k * 142857 us, k = 0..7, all below 1 s
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].first, 0) << "consumer ran late at scan " << i;
    EXPECT_EQ(seen[i].second, static_cast<int>(i));
  }
  EXPECT_EQ(runner.Stats(1).activations, 8);
}

TEST(RunnerTest, AddTaskRejectsBadRows) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  VirtualRunner runner(&clock, &registry);
  auto noop = [](TaskContext&) {};
  EXPECT_TRUE(runner.AddTask({Periodic("a", 10.0, 100), noop}).ok());
  EXPECT_EQ(runner.AddTask({Periodic("a", 10.0, 100), noop}).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(runner.AddTask({Periodic("b", 10.0, 0), noop}).code(), StatusCode::kInvalidArgument);
  TaskSpec both = Periodic("c", 10.0, 100);
  both.trigger_channel = "SCAN";
  EXPECT_EQ(runner.AddTask({both, noop}).code(), StatusCode::kInvalidArgument);
  TaskSpec trig;
  trig.name = "d";
  trig.trigger_channel = "NOPE";
  trig.budget_us = 10;
  const Status s = runner.AddTask({trig, noop});
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("NOPE"), std::string::npos);
  EXPECT_EQ(runner.AddTask({Periodic("e", 10.0, 100), nullptr}).code(),
            StatusCode::kInvalidArgument);
}

// The steady-clock runner: behaviour, not timing (the wake-up figures are a benchmark).
TEST(RealtimeRunnerTest, ReleasesStayOnTheAbsoluteGrid) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  RealtimeRunner runner(clock, &registry);
  std::atomic<std::int64_t> off_grid{0};
  std::atomic<std::int64_t> count{0};
  TimeUs start = -1;
  ASSERT_TRUE(runner
                  .AddTask({Periodic("p", 200.0, 2'000),
                            [&](TaskContext& ctx) {
                              if (ctx.activation == 0) start = ctx.release_us;
                              // On the grid even when a loaded machine made it skip releases.
                              if ((ctx.release_us - start) % 5'000 != 0) ++off_grid;
                              ++count;
                            }})
                  .ok());
  runner.Run(500'000);
  EXPECT_EQ(off_grid.load(), 0);
  EXPECT_GT(count.load(), 10);  // 100 nominal; a loaded machine may skip some
  EXPECT_LE(count.load(), 101);
  // Every release of the 0.5 s is either run or counted missed (the one due exactly at the end
  // may win the race with the stop).
  const std::int64_t accounted = runner.Stats(0).activations + runner.Stats(0).missed_deadlines;
  EXPECT_GE(accounted, 100);
  EXPECT_LE(accounted, 101);
  EXPECT_EQ(runner.Stats(0).activations, count.load());
}

TEST(RealtimeRunnerTest, OverrunIsCountedAndOthersKeepTheirRate) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  RealtimeRunner runner(clock, &registry);
  ASSERT_TRUE(runner
                  .AddTask({Periodic("slow", 100.0, 1'000),
                            [](TaskContext&) {
                              std::this_thread::sleep_for(std::chrono::milliseconds(25));
                            }})
                  .ok());
  std::atomic<std::int64_t> fast{0};
  ASSERT_TRUE(runner.AddTask({Periodic("fast", 100.0, 5'000), [&](TaskContext&) { ++fast; }}).ok());
  runner.Run(kUsPerSecond);
  const TaskStatsSnapshot slow = runner.Stats(0);
  EXPECT_EQ(slow.overruns, slow.activations);
  EXPECT_GE(slow.missed_deadlines, 2 * (slow.activations - 1));
  EXPECT_LE(slow.activations, 40);
  // The fast task has its own thread: about 100 activations whatever the slow one does (a
  // generous bound: CI machines are shared; the wake-up figures are the benchmark's job).
  EXPECT_GE(fast.load(), 50);
}

TEST(RealtimeRunnerTest, RequestStopEndsRunPromptly) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  auto& ch = registry.AddLatest<int>({"EVENT", "int", 0.0, false});
  RealtimeRunner runner(clock, &registry);
  ASSERT_TRUE(runner.AddTask({Periodic("slow_rate", 0.5, 1'000), [](TaskContext&) {}}).ok());
  TaskSpec trig;
  trig.name = "on_event";
  trig.trigger_channel = "EVENT";
  trig.budget_us = 1'000;
  std::atomic<int> events{0};
  ASSERT_TRUE(runner.AddTask({trig, [&](TaskContext&) { ++events; }}).ok());
  std::thread t([&] { runner.Run(0); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ch.Publish(clock.NowUs(), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const TimeUs asked = clock.NowUs();
  runner.RequestStop();
  t.join();
  EXPECT_LT(clock.NowUs() - asked, 500'000);  // a 2 s period task wakes for the stop at once
  EXPECT_EQ(events.load(), 1);
}

TEST(RealtimeRunnerTest, CheckAliveNamesAStuckTask) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  RealtimeRunner runner(clock, &registry);
  std::atomic<bool> release{false};
  ASSERT_TRUE(runner.AddTask({Periodic("ok", 100.0, 1'000), [](TaskContext&) {}}).ok());
  ASSERT_TRUE(runner
                  .AddTask({Periodic("stuck", 100.0, 1'000),
                            [&](TaskContext& ctx) {
                              while (ctx.activation == 0 && !release.load())
                                std::this_thread::sleep_for(std::chrono::milliseconds(5));
                            }})
                  .ok());
  std::thread t([&] { runner.Run(0); });
  while (runner.start_time_us() < 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(runner.CheckAlive().ok()) << runner.CheckAlive().message();
  EXPECT_TRUE(runner.StoppedTasks().empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(1'100));
  const Status alive = runner.CheckAlive();
  EXPECT_FALSE(alive.ok());
  EXPECT_NE(alive.message().find("stuck"), std::string::npos) << alive.message();
  // The supervisor's field: the names, not a message to parse.
  EXPECT_EQ(runner.StoppedTasks(), std::vector<std::string>{"stuck"});
  release = true;
  runner.RequestStop();
  t.join();
}

}  // namespace
}  // namespace autopilot::core
