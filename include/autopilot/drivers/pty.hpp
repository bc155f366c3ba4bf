#pragma once
// The pseudo-terminal rig: PtyPair opens a pty (posix_openpt) with both sides in raw mode, so a
// real driver can open the slave path as its serial port; PacedWriter writes a byte stream into
// a file descriptor (the pty master) at a UART's pace (BytePacer), so the simulator and the tests
// feed real drivers the bytes a real device would, at its timing.
// Units: times in us; baud in bits/s.
// Thread-safety: none; a PtyPair or PacedWriter belongs to one thread (the master side and the
// driver on the slave side may run in different threads).
// Edges: PtyPair holds a slave descriptor open so the master never sees EIO while the driver
// reopens; Close() closes both sides and the driver sees a disconnect (EIO/HUP), as when a USB
// adapter is pulled. PacedWriter keeps at most max_queue_bytes and drops (and counts) the rest;
// a full pty buffer (reader too slow) keeps bytes queued: backpressure, not loss.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <span>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/byte_pacer.hpp"
#include "autopilot/drivers/byte_source.hpp"

namespace autopilot::drivers {

class PtyPair {
 public:
  // Opens a new pair; Unavailable when the system has no ptys left.
  static core::StatusOr<PtyPair> Create();

  PtyPair() = default;  // closed
  ~PtyPair();
  PtyPair(PtyPair&& other) noexcept;
  PtyPair& operator=(PtyPair&& other) noexcept;
  PtyPair(const PtyPair&) = delete;
  PtyPair& operator=(const PtyPair&) = delete;

  bool is_open() const { return master_fd_ >= 0; }
  int master_fd() const { return master_fd_; }                   // non-blocking; -1 when closed
  const std::string& slave_path() const { return slave_path_; }  // "/dev/pts/7"
  // The baud rate the driver set on the slave (a pty carries bytes at any rate; a device model
  // can still see whether the host opened it at its rate); 0 when it cannot be read.
  int SlaveBaud() const;

  // Writes all of `data` into the master (the driver reads it on the slave), waiting at most
  // `timeout_us` for buffer space.
  IoResult WriteMaster(std::span<const std::uint8_t> data, core::DurationUs timeout_us);
  // Reads what the driver wrote on the slave, waiting at most `timeout_us`.
  IoResult ReadMaster(std::span<std::uint8_t> buf, core::DurationUs timeout_us);
  void Close();

 private:
  int master_fd_ = -1;
  int slave_fd_ = -1;
  std::string slave_path_;
};

struct PacedWriterOptions {
  BytePacerOptions pacing;                 // the line being imitated
  std::size_t max_queue_bytes = 1u << 20;  // queue bound, bytes, >= 1; excess is dropped
  // WriteRealTime writes at most once per this, batching the bytes due since (a USB serial
  // adapter hands bytes over in 1 ms frames); bytes still never leave before they are due.
  // us, in [0, 100'000]; 0 = a write per byte.
  core::DurationUs min_write_interval_us = 1000;
  core::Status Validate() const;
};

struct PacedWriterCounters {
  std::uint64_t bytes_written = 0;
  std::uint64_t bytes_dropped = 0;  // over max_queue_bytes at Enqueue
  std::uint64_t write_errors = 0;   // write() failed with something other than EAGAIN
};

class PacedWriter {
 public:
  // `fd` is not owned and must stay open while the writer is used; `options` must be valid.
  PacedWriter(int fd, const PacedWriterOptions& options);

  // Queues bytes handed to the line at `now_us`; returns how many were accepted.
  std::size_t Enqueue(std::span<const std::uint8_t> data, core::TimeUs now_us);
  // Writes the queued bytes that are due by `now_us` without blocking (virtual or real time):
  // kData with the count written, kTimeout when nothing was due or the fd was full, kError on
  // a write error (the queue is kept).
  IoResult Pump(core::TimeUs now_us);
  // Real time: queues `data` and writes it at line pace, sleeping between bytes, until it is all
  // out or `timeout_us` passes. `clock` must be a real clock: a virtual one returns kError (use
  // Enqueue/Pump with the simulation time instead).
  IoResult WriteRealTime(std::span<const std::uint8_t> data, const core::Clock& clock,
                         core::DurationUs timeout_us);

  std::size_t queued() const { return queue_.size(); }
  core::TimeUs NextDueUs(core::TimeUs now_us) const { return pacer_.NextDueUs(now_us); }
  const PacedWriterCounters& counters() const { return counters_; }

 private:
  int fd_;
  std::size_t max_queue_bytes_;
  core::DurationUs min_write_interval_us_;
  BytePacer pacer_;
  std::deque<std::uint8_t> queue_;
  PacedWriterCounters counters_;
};

}  // namespace autopilot::drivers
