#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "lcm_log_writer.hpp"
#include "autopilot/core/runner.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/runtime_stats_t.hpp"
#include "autopilot/telemetry/lcm_encoder.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"
#include "autopilot/telemetry/log_compare.hpp"
#include "autopilot/telemetry/telemetry_task.hpp"

namespace autopilot::telemetry {
namespace {

template <class T>
T Decode(const std::vector<std::uint8_t>& bytes) {
  T out;
  EXPECT_EQ(out.decode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return out;
}

TEST(LcmEncoderTest, TheLoggedBytesCarryTheChannelHeader) {
  core::VirtualClock clock(1300);
  core::ChannelRegistry registry(clock);
  auto& ch = registry.AddLatest<autopilot::drive_command_t>(
      {"DRIVE_COMMAND", "autopilot.drive_command_t", 50.0, true},
      LcmEncoder<autopilot::drive_command_t>());
  autopilot::drive_command_t c{};
  c.enabled = true;
  c.speed_mps = 0.8f;
  c.steering_rad = -0.2f;
  ch.Publish(1200, c);
  const auto m = ch.Publish(1234, c);
  // In the process too, the payload's header is the channel's.
  EXPECT_EQ(m->payload.header.seq, m->header.seq);
  EXPECT_EQ(m->payload.header.publish_time_us, 1300);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(ch.Encode(m.get(), &bytes));
  const auto d = Decode<autopilot::drive_command_t>(bytes);
  EXPECT_EQ(d.header.sample_time_us, 1234);
  EXPECT_EQ(d.header.publish_time_us, 1300);
  EXPECT_EQ(d.header.seq, 1);
  EXPECT_TRUE(d.header.valid);
  EXPECT_TRUE(d.enabled);
  EXPECT_FLOAT_EQ(d.speed_mps, 0.8f);
  EXPECT_FLOAT_EQ(d.steering_rad, -0.2f);
}

TEST(LcmEncoderDeathTest, ATypeNameThatIsNotTheCarriedTypeAborts) {
  core::VirtualClock clock;
  core::ChannelRegistry registry(clock);
  EXPECT_DEATH(registry.AddLatest<autopilot::drive_command_t>(
                   {"X", "autopilot.safety_status_t", 1.0, false}),
               "carries autopilot.drive_command_t");
}

TEST(LcmSinkTest, ReportsWhatItCannotOpen) {
  LcmSinkOptions o;
  o.lcm_url = "";
  o.log_path = "/nonexistent-dir/x.lcm";
  auto s = LcmSink::Create(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("/nonexistent-dir/x.lcm"), std::string::npos);
  o.log_path = "";
  o.lcm_url = "nosuchprovider://";
  s = LcmSink::Create(o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("nosuchprovider://"), std::string::npos);
  o.lcm_url = "";
  o.log_flush_period_s = 0;
  EXPECT_FALSE(LcmSink::Create(o).ok());
}

struct LoggedRun {
  std::map<std::string, int> events;
  std::vector<autopilot::runtime_stats_t> stats;
  std::vector<std::int64_t> timestamps;
};

LoggedRun ReadLog(const std::string& path) {
  LoggedRun run;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good());
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    ++run.events[e->channel];
    run.timestamps.push_back(e->timestamp);
    if (e->channel == kRuntimeStatsChannel) {
      autopilot::runtime_stats_t s;
      EXPECT_GT(s.decode(e->data, 0, e->datalen), 0);
      run.stats.push_back(s);
    }
  }
  return run;
}

TEST(TelemetryTaskTest, LogsEveryLoggedMessageAndStatsOncePerPeriod) {
  core::VirtualClock clock;
  core::ChannelRegistry registry(clock);
  auto& cmd = registry.AddLatest<autopilot::drive_command_t>(
      {"DRIVE_COMMAND", "autopilot.drive_command_t", 50.0, true},
      LcmEncoder<autopilot::drive_command_t>());
  auto& quiet = registry.AddLatest<int>({"INTERNAL", "int", 100.0, false});
  core::VirtualRunner runner(&clock, &registry);
  LcmSinkOptions so;
  so.lcm_url = "";
  so.log_path = testing::TempDir() + "/telemetry_test.lcm";
  auto sink = LcmSink::Create(so);
  ASSERT_TRUE(sink.ok()) << sink.status().message();
  TelemetryTask telemetry(TelemetryOptions{}, &registry, &runner, sink->get());

  ASSERT_TRUE(runner
                  .AddTask({{"gate", core::PeriodFromRateUs(50.0), "", 1000, 0, -1},
                            [&](core::TaskContext& ctx) {
                              autopilot::drive_command_t c{};
                              cmd.Publish(ctx.now_us, c);
                              quiet.Publish(ctx.now_us, 1);
                              quiet.Publish(ctx.now_us, 2);
                              ctx.simulated_cost_us = 300;
                            }})
                  .ok());
  ASSERT_TRUE(runner
                  .AddTask({{"telemetry", core::PeriodFromRateUs(10.0), "", 20000, 0, -1},
                            [&](core::TaskContext& ctx) { telemetry.Step(ctx); }})
                  .ok());
  runner.Run(3 * core::kUsPerSecond);
  telemetry.Flush(clock.NowUs());
  (*sink)->Close();

  const LoggedRun run = ReadLog(so.log_path);
  EXPECT_EQ(run.events.at("DRIVE_COMMAND"), 150);  // 50 Hz for 3 s, none lost
  EXPECT_EQ(run.events.count("INTERNAL"), 0u);     // not logged
  ASSERT_EQ(run.stats.size(), 3u);                 // at 1 s, 2 s, and the final flush at 3 s
  for (std::size_t i = 1; i < run.timestamps.size(); ++i)
    EXPECT_GE(run.timestamps[i], run.timestamps[i - 1]);

  const autopilot::runtime_stats_t& s = run.stats[1];
  EXPECT_EQ(s.header.publish_time_us, 2 * core::kUsPerSecond);
  EXPECT_EQ(s.uptime_us, 2 * core::kUsPerSecond);
  ASSERT_EQ(s.num_tasks, 2);
  EXPECT_EQ(s.tasks[0].name, "gate");
  // At 2 s the gate (first in the table) has already run its release at 2 s: 0, 20 ms ... 2 s.
  EXPECT_EQ(s.tasks[0].activations, 101);
  EXPECT_EQ(s.tasks[0].exec_max_us, 300);
  EXPECT_EQ(s.tasks[0].period_us, 20'000);
  ASSERT_EQ(s.num_channels, 3);
  std::map<std::string, autopilot::channel_stats_t> by_name;
  for (const auto& c : s.channels) by_name[c.name] = c;
  EXPECT_DOUBLE_EQ(by_name.at("DRIVE_COMMAND").rate_hz, 50.0);
  EXPECT_DOUBLE_EQ(by_name.at("INTERNAL").rate_hz, 100.0);
  EXPECT_EQ(by_name.at("INTERNAL").published, 202);
  EXPECT_EQ(by_name.at("DRIVE_COMMAND").age_us, 0);
  EXPECT_EQ(by_name.at(kRuntimeStatsChannel).age_us, core::kUsPerSecond);
  EXPECT_TRUE(by_name.at("DRIVE_COMMAND").logged);
  EXPECT_EQ(by_name.at("DRIVE_COMMAND").kind, "latest");
  EXPECT_EQ(s.log_tap_dropped, 0);
}


const ChannelComparison& Row(const std::vector<ChannelComparison>& rows, const std::string& name) {
  for (const auto& r : rows) {
    if (r.channel == name) return r;
  }
  static const ChannelComparison none;
  ADD_FAILURE() << name << " not compared";
  return none;
}

// Times count from each log's first event; per channel, the first event that differs in time or
// bytes is named, and a channel one log has more of says from where.
TEST(LogCompareTest, NamesTheFirstDifferenceOfEachChannel) {
  const std::string a = ::testing::TempDir() + "/compare_a.lcm";
  const std::string b = ::testing::TempDir() + "/compare_b.lcm";
  WriteLcmLog<std::string>(a, {{"RUN_INFO", 1000, "x"},
               {"POSE", 2000, "p0"},
               {"SCAN", 2000, "s0"},
               {"POSE", 3000, "p1"},
               {"DRIVE", 3000, "d0"},
               {"SCAN", 4000, "s1"},
               {"DRIVE", 5000, "d1"}});
  // Shifted by 500 us as a whole; SCAN's second event one byte off, DRIVE's late, POSE longer.
  WriteLcmLog<std::string>(b, {{"RUN_INFO", 1500, "x"},
               {"POSE", 2500, "p0"},
               {"SCAN", 2500, "s0"},
               {"POSE", 3500, "p1"},
               {"DRIVE", 3500, "d0"},
               {"SCAN", 4500, "sX"},
               {"DRIVE", 5600, "d1"},
               {"POSE", 6500, "p2"}});
  const auto rows = CompareLogs(a, b);
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 4u);
  EXPECT_EQ(rows->front().channel, "DRIVE");  // sorted by name
  EXPECT_TRUE(Row(*rows, "RUN_INFO").same());
  const auto& scan = Row(*rows, "SCAN");
  EXPECT_FALSE(scan.same());
  EXPECT_EQ(scan.equal, 1);
  EXPECT_NE(scan.first_difference.find("byte 1 of 2"), std::string::npos) << scan.first_difference;
  const auto& drive = Row(*rows, "DRIVE");
  EXPECT_EQ(drive.equal, 1);
  EXPECT_NE(drive.first_difference.find("0.004000 s against 0.004100 s"), std::string::npos)
      << drive.first_difference;
  const auto& pose = Row(*rows, "POSE");
  EXPECT_EQ(pose.a_events, 2);
  EXPECT_EQ(pose.b_events, 3);
  EXPECT_NE(pose.first_difference.find("only the second log has events from 2"), std::string::npos)
      << pose.first_difference;
  const std::string text = FormatComparison(*rows);
  EXPECT_NE(text.find("RUN_INFO"), std::string::npos);
  EXPECT_NE(text.find("equal"), std::string::npos);

  // A log compared with itself is equal everywhere; a channel in neither is equal with none.
  const auto self = CompareLogs(a, a, {"POSE", "SCAN", "ROUTE"});
  ASSERT_TRUE(self.ok());
  for (const auto& r : *self) EXPECT_TRUE(r.same()) << r.channel << ": " << r.first_difference;
  EXPECT_EQ(Row(*self, "ROUTE").a_events, 0);
  // A log that cannot be opened is a clear error.
  const auto missing = CompareLogs(a, ::testing::TempDir() + "/no_such.lcm");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no_such.lcm"), std::string::npos);
}

}  // namespace
}  // namespace autopilot::telemetry
