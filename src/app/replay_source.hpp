#pragma once
// Plays an LCM log on the virtual clock: each event is forwarded (through the registry's log tap,
// so the output log stays in time order) at its logged time relative to the log's start, rounded
// up to the replay task's 1 ms period. Input channels with a decoder (the drivers' SCAN, IMU,
// GNSS_FIX, MEGA_STATE) are decoded and published into their typed channels with their logged
// sample time and validity, so the tasks downstream of the drivers (estimation) run on them. Other
// channels this process computes itself (it registers them) are not forwarded but counted: replay
// recomputes them, as process-replay tests do. An event that does not decode is counted and
// skipped.
// Thread-safety: one task.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/task.hpp"

namespace autopilot::app {

struct ReplayChannelSummary {
  std::int64_t events = 0;
  std::int64_t bytes = 0;
  bool recomputed = false;  // registered by this process: not forwarded
  bool decoded = false;     // an input: decoded into its typed channel
  std::int64_t undecodable = 0;
};

// Decodes one logged event and publishes it; false when it does not decode.
using ReplayDecoder = std::function<bool(const void* data, int size)>;

class ReplaySource {
 public:
  static core::StatusOr<std::unique_ptr<ReplaySource>> Open(const std::string& path,
                                                            core::ChannelRegistry* registry);
  ~ReplaySource();

  // Events of `channel` go through `decoder` instead of being forwarded or dropped.
  void AddDecoder(const std::string& channel, ReplayDecoder decoder);

  // Forwards every event due at or before ctx.now_us.
  void Step(core::TaskContext& ctx);
  bool finished() const { return finished_; }
  const std::map<std::string, ReplayChannelSummary>& summary() const { return summary_; }
  std::int64_t log_span_us() const { return last_log_us_ - first_log_us_; }

 private:
  class Impl;
  ReplaySource(std::unique_ptr<Impl> impl, core::ChannelRegistry* registry);

  std::unique_ptr<Impl> impl_;
  core::ChannelRegistry* const registry_;
  std::map<std::string, ReplayChannelSummary> summary_;
  std::map<std::string, ReplayDecoder> decoders_;
  core::TimeUs start_us_ = -1;  // virtual time of the log's first event
  std::int64_t first_log_us_ = -1;
  std::int64_t last_log_us_ = -1;
  bool finished_ = false;
};

}  // namespace autopilot::app
