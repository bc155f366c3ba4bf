#pragma once
// Time types and the clock abstraction: no algorithm reads a clock; they are given `now`.

#include <atomic>
#include <cstdint>

namespace autopilot::core {

using TimeUs = std::int64_t;      // a point on the process clock, microseconds
using DurationUs = std::int64_t;  // a span of time, microseconds

constexpr DurationUs kUsPerSecond = 1'000'000;

constexpr DurationUs PeriodFromRateUs(double rate_hz) {
  return rate_hz > 0.0 ? static_cast<DurationUs>(1e6 / rate_hz + 0.5) : 0;
}
constexpr double ToSeconds(DurationUs us) { return static_cast<double>(us) * 1e-6; }
constexpr DurationUs FromSeconds(double s) {
  return static_cast<DurationUs>(s * 1e6 + (s >= 0 ? 0.5 : -0.5));
}

// Thread-safety: NowUs() may be called from any thread.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual TimeUs NowUs() const = 0;
  // True for the virtual clock: nobody may sleep on it; the runner steps it.
  virtual bool IsVirtual() const = 0;
};

// The robot's clock: CLOCK_MONOTONIC in microseconds (never steps back, unaffected by NTP jumps).
class SteadyClock final : public Clock {
 public:
  TimeUs NowUs() const override;
  bool IsVirtual() const override { return false; }
};

// Simulation and replay: time moves only when the owner advances it. Starts at `start_us`.
// Thread-safety: reads from any thread; AdvanceTo from the one thread that steps the runner.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(TimeUs start_us = 0) : now_us_(start_us) {}
  TimeUs NowUs() const override { return now_us_.load(std::memory_order_acquire); }
  bool IsVirtual() const override { return true; }
  // Moves time forward to `t_us`; a `t_us` in the past is a broken invariant and aborts.
  void AdvanceTo(TimeUs t_us);

 private:
  std::atomic<TimeUs> now_us_;
};

}  // namespace autopilot::core
