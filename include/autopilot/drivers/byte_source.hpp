#pragma once
// ByteSource: the stream of bytes a driver reads (serial port, TCP client, UDP socket), with the
// state, last error and counters that telemetry shows; a lost source reopens by itself.
// Units: timeouts in microseconds (core::DurationUs, real waits); counters count bytes or events
// since construction. The caller stamps what it reads with its own clock.
// Thread-safety: one thread calls ReadSome/Write/Open/Close; state(), last_error() and counters()
// may be called from any thread.
// Edges: a timeout <= 0 polls without waiting; an empty buffer returns {0, kTimeout} at once;
// while the source is lost ReadSome waits (at most the timeout) for the next reopen attempt and
// returns kClosed; after Close() it returns kClosed at once and never reopens.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <span>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::drivers {

enum class IoStatus {
  kData,     // `bytes` > 0 were read (or, for Write, all bytes were written)
  kTimeout,  // nothing (or, for Write, not everything) moved before the timeout
  kClosed,   // the source is not open: lost, waiting to reopen, or closed by the owner
  kError,    // this call failed; the source closed itself and will reopen
};
const char* IoStatusName(IoStatus status);

struct IoResult {
  std::size_t bytes = 0;
  IoStatus status = IoStatus::kTimeout;
};

enum class SourceState {
  kClosed,     // never opened, or Close() was called: no reopen attempts
  kOpen,       // reading and writing
  kReopening,  // lost (or failed at Open): retrying on the source's schedule
};
const char* SourceStateName(SourceState state);

// A snapshot of a source's counters.
struct ByteSourceCounters {
  std::uint64_t bytes_in = 0;
  std::uint64_t bytes_out = 0;
  std::uint64_t reopens = 0;        // successful automatic reopens (after a loss or failed Open)
  std::uint64_t disconnects = 0;    // the device or peer went away (HUP, EIO, ENODEV, EOF)
  std::uint64_t errors = 0;         // failed reads, writes, ioctls; truncated datagrams
  std::uint64_t open_failures = 0;  // failed open or connect attempts
};

class ByteSource {
 public:
  virtual ~ByteSource() = default;

  // Reads what is available, waiting at most `timeout_us` for the first byte.
  virtual IoResult ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) = 0;
  // Writes all of `data`, waiting at most `timeout_us`; `bytes` says how much went out.
  // Receive-only sources return {0, kError}. Writes never trigger a reopen (reads do).
  virtual IoResult Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) = 0;
  // Stops reading and reopening; idempotent.
  virtual void Close() = 0;
  // "serial /dev/ttyUSB0 128000 baud", "tcp 192.168.1.20:10110", "udp 0.0.0.0:10110".
  virtual std::string Describe() const = 0;

  SourceState state() const { return state_.load(std::memory_order_acquire); }
  std::string last_error() const;  // "" until the first failure; kept after recovery
  ByteSourceCounters counters() const;

 protected:
  // A lost source's reopen attempt (state kReopening): once `*next_attempt_us` on `clock` is due
  // (waiting at most until `deadline_us`, real time), calls `open`; a failure is counted and
  // recorded and the next attempt is `retry_us` later. True when the source is open afterwards.
  bool ReopenWhenDue(const core::Clock& clock, core::TimeUs deadline_us,
                     core::TimeUs* next_attempt_us, core::DurationUs retry_us,
                     const std::function<core::Status()>& open);
  void SetState(SourceState state) { state_.store(state, std::memory_order_release); }
  void SetLastError(std::string error);
  void CountIn(std::size_t n) { Add(bytes_in_, n); }
  void CountOut(std::size_t n) { Add(bytes_out_, n); }
  void CountReopen() { Add(reopens_, 1); }
  void CountDisconnect() { Add(disconnects_, 1); }
  void CountError() { Add(errors_, 1); }
  void CountOpenFailure() { Add(open_failures_, 1); }

 private:
  static void Add(std::atomic<std::uint64_t>& cell, std::size_t n) {
    cell.fetch_add(static_cast<std::uint64_t>(n), std::memory_order_relaxed);
  }

  std::atomic<SourceState> state_{SourceState::kClosed};
  std::atomic<std::uint64_t> bytes_in_{0};
  std::atomic<std::uint64_t> bytes_out_{0};
  std::atomic<std::uint64_t> reopens_{0};
  std::atomic<std::uint64_t> disconnects_{0};
  std::atomic<std::uint64_t> errors_{0};
  std::atomic<std::uint64_t> open_failures_{0};
  mutable std::mutex error_mutex_;
  std::string last_error_;
};

}  // namespace autopilot::drivers
