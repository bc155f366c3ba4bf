#pragma once
// Plays an LCM log on the virtual clock, for `autopilot replay`. Each event is due at its logged
// time relative to the log's start. The rows replay does not run (the drivers, the simulated
// devices, the camera's nodes: live_only in the task table) are played by stand-ins with their
// rate and priority, each delivering the logged events of its own outputs into their typed
// channels (Deliver), so the rows downstream of them run on the same messages at the same point
// of the same instant as in the logged run. Channels this process computes itself are counted and
// not forwarded (replay recomputes them, as process-replay tests do); channels that nothing here
// computes or decodes (the drivers' statistics) are forwarded to the log at their logged time.
// An event that does not decode is counted and skipped.
// Thread-safety: one runner thread (the virtual runner).

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/core/channel_registry.hpp"
#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/run_info_t.hpp"

namespace autopilot::telemetry {

struct ReplayChannelSummary {
  std::int64_t events = 0;
  std::int64_t bytes = 0;
  bool recomputed = false;  // registered by this process: not forwarded
  bool decoded = false;     // an input: decoded into its typed channel
  std::int64_t undecodable = 0;
};

// Decodes one logged event and publishes it; false when it does not decode.
using ReplayDecoder = std::function<bool(const void* data, int size)>;

// The logged run's RUN_INFO (how it was started), when the log holds one that decodes.
std::optional<autopilot::run_info_t> ReadRunInfo(const std::string& path);

class ReplaySource {
 public:
  static core::StatusOr<std::unique_ptr<ReplaySource>> Open(const std::string& path,
                                                            core::ChannelRegistry* registry);
  ~ReplaySource();

  // Events of `channel` are queued for Deliver and go through `decoder` there.
  void AddInput(const std::string& channel, ReplayDecoder decoder);

  // Reads every event due at or before now_us: inputs are queued, channels this process computes
  // are counted and dropped, the rest is forwarded to the log at its logged time.
  void Advance(core::TimeUs now_us);
  // Decodes and publishes the queued events of `channels` due at or before now_us, in log order.
  void Deliver(const std::vector<std::string>& channels, core::TimeUs now_us);
  // The whole log is read and delivered, and now_us is past its last event.
  bool finished(core::TimeUs now_us) const;

  const std::map<std::string, ReplayChannelSummary>& summary() const { return summary_; }
  std::int64_t log_span_us() const { return last_log_us_ - first_log_us_; }

 private:
  class Impl;
  struct Queued {
    core::TimeUs due_us;
    std::vector<std::uint8_t> data;
  };
  struct Input {
    ReplayDecoder decoder;
    std::deque<Queued> queue;
  };
  ReplaySource(std::unique_ptr<Impl> impl, core::ChannelRegistry* registry);

  std::unique_ptr<Impl> impl_;
  core::ChannelRegistry* const registry_;
  std::map<std::string, ReplayChannelSummary> summary_;
  std::map<std::string, Input> inputs_;
  std::int64_t queued_ = 0;     // input events read, not yet delivered
  core::TimeUs start_us_ = -1;  // virtual time of the log's first event
  core::TimeUs last_due_us_ = -1;
  std::int64_t first_log_us_ = -1;
  std::int64_t last_log_us_ = -1;
  bool at_end_ = false;
};

}  // namespace autopilot::telemetry
