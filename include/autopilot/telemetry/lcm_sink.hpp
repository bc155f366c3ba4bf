#pragma once
// Where telemetry goes: an LCM network provider (for lcm-spy and other processes) and/or an
// LCM log file (lcm-logger's format, read by lcm-logplayer and `autopilot replay`).
// Thread-safety: one thread (the telemetry task) publishes; Close from the same thread or after
// it has stopped.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::telemetry {

struct LcmSinkOptions {
  // LCM provider URL; "" = no network output. The default stays on this host: ttl=0.
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  // LCM log to write everything published to; "" = none. An existing file is replaced.
  std::string log_path;
  // How often the log is flushed to the kernel, so that a crash loses at most this much, s.
  double log_flush_period_s = 1.0;

  core::Status Validate() const;
};

struct LcmSinkCounters {
  std::int64_t published = 0;
  std::int64_t publish_errors = 0;  // network publish failures (counted, not fatal)
  std::int64_t logged = 0;
  std::int64_t log_errors = 0;
};

class LcmSink {
 public:
  // Fails when the LCM URL cannot be opened or the log file cannot be created.
  static core::StatusOr<std::unique_ptr<LcmSink>> Create(const LcmSinkOptions& options);
  ~LcmSink();

  // One event, stamped `time_us` in the log.
  void Publish(const std::string& channel, core::TimeUs time_us,
               const std::vector<std::uint8_t>& data);
  // Also hands every event published to `tap` (e.g. FoxgloveServer::Offer), on the publishing
  // thread; it must not block.
  using Tap = std::function<void(const std::string& channel, core::TimeUs time_us,
                                 const std::vector<std::uint8_t>& data)>;
  void SetTap(Tap tap) { tap_ = std::move(tap); }
  // Flushes the log if `log_flush_period_s` has passed since the last flush at `now_us`.
  void MaybeFlush(core::TimeUs now_us);
  // Flushes and closes the log; further publishes go to the network only.
  void Close();
  LcmSinkCounters counters() const { return counters_; }

 private:
  class Impl;
  explicit LcmSink(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  LcmSinkCounters counters_;
  Tap tap_;
};

}  // namespace autopilot::telemetry
