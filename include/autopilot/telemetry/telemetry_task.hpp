#pragma once
// The telemetry task: encodes every message published to a logged channel (and every raw event
// pushed to the tap, e.g. by replay), in publish order, to the LCM sink, and once per stats period
// publishes RUNTIME_STATS: every task's timing statistics and every channel's rate and age.
// Thread-safety: Step from the telemetry task only.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/runner.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"
#include "autopilot/runtime_stats_t.hpp"
#include "autopilot/telemetry/lcm_sink.hpp"

namespace autopilot::telemetry {

inline constexpr const char* kRuntimeStatsChannel = "RUNTIME_STATS";

struct TelemetryOptions {
  double stats_period_s = 1.0;  // period of RUNTIME_STATS, s, in [0.1, 60]
  core::Status Validate() const;
};

// Per-channel rates over a window: the difference of publish counts between two snapshots.
class ChannelRateMeter {
 public:
  // Starts the first window at `t_us` with every count at zero.
  void Start(core::TimeUs t_us) { last_time_us_ = t_us; }
  // Fills one channel_stats_t per registered channel at `now_us`.
  std::vector<autopilot::channel_stats_t> Measure(const core::ChannelRegistry& registry,
                                                  core::TimeUs now_us);

 private:
  std::vector<std::int64_t> last_published_;
  core::TimeUs last_time_us_ = -1;
};

autopilot::task_stats_t ToLcm(const core::TaskSpec& spec, const core::TaskStatsSnapshot& stats);

class TelemetryTask {
 public:
  // Registers RUNTIME_STATS in `registry`; `sink` may be null (stats still built, nothing sent).
  TelemetryTask(const TelemetryOptions& options, core::ChannelRegistry* registry,
                const core::Runner* runner, LcmSink* sink);

  void Step(core::TaskContext& ctx);
  // Publishes final stats and sends what the tap still holds (at shutdown, after the tasks
  // stopped).
  void Flush(core::TimeUs now_us);
  std::int64_t encoded() const { return encoded_; }

 private:
  void PublishStats(core::TimeUs now_us);
  void DrainTap(core::TimeUs now_us);

  const TelemetryOptions options_;
  core::ChannelRegistry* const registry_;
  const core::Runner* const runner_;
  LcmSink* const sink_;
  core::LatestChannel<autopilot::runtime_stats_t>& stats_channel_;
  ChannelRateMeter rates_;
  core::TimeUs next_stats_us_ = -1;
  std::vector<core::TapRecord> records_;  // reused between steps
  std::vector<std::uint8_t> buffer_;      // reused between encodes
  core::TimeUs last_written_us_ = 0;
  std::int64_t encoded_ = 0;
};

}  // namespace autopilot::telemetry
