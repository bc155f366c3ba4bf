#pragma once
// SerialPort: a ByteSource on a tty device (USB adapter, UART or pty slave) in raw 8N1 mode, no
// flow control, at any baud rate (termios2 BOTHER: 128000 for the YDLIDAR X4 works), with DTR
// control and reconnect: when the device disappears (HUP, EIO, ENODEV) the port closes, counts a
// disconnect, and retries the same path every reopen_period_s, re-applying baud, mode and DTR.
// Units: baud in bits/s; periods in s (Options), timeouts in us (calls).
// Thread-safety: as ByteSource (one user thread; state/counters/last_error from any thread).
// Clock: the reopen schedule runs on the clock given at construction (it must outlive the port);
// waits inside one call are real time and bounded by the call's timeout.
// Edges: a missing device at Open() returns NotFound with the path and leaves the port
// kReopening (the next ReadSome calls retry); bad Options leave it kClosed. A pty has no modem
// lines: SetDtr on a pty returns FailedPrecondition (ENOTTY) and the port stays open.

#include <cstdint>
#include <span>
#include <string>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/byte_source.hpp"

namespace autopilot::drivers {

enum class DtrAtOpen {
  kUnchanged,  // leave the line as the driver left it (the kernel raises DTR on open)
  kAssert,     // raise DTR at every (re)open (the X4 USB adapter runs the motor on DTR)
  kClear,      // drop DTR at every (re)open
};

enum class FlushQueue { kInput, kOutput, kBoth };

struct SerialPortOptions {
  std::string path;                       // device, e.g. /dev/ttyUSB0 or a /dev/serial/by-id link
  int baud = 115200;                      // line rate, bits/s, in [50, 12'000'000], any value
  DtrAtOpen dtr = DtrAtOpen::kUnchanged;  // DTR at every (re)open; SetDtr() overrides it
  double reopen_period_s = 1.0;           // retry period while lost, s, in [0.001, 60]
  bool exclusive = true;                  // TIOCEXCL: other non-root openers get EBUSY
  bool flush_on_open = true;              // drop bytes the kernel queued before the (re)open
  core::Status Validate() const;
};

class SerialPort final : public ByteSource {
 public:
  SerialPort(SerialPortOptions options, const core::Clock& clock);
  ~SerialPort() override;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // Validates the options and opens the device; on a device failure the port keeps retrying.
  core::Status Open();
  IoResult ReadSome(std::span<std::uint8_t> buf, core::DurationUs timeout_us) override;
  IoResult Write(std::span<const std::uint8_t> data, core::DurationUs timeout_us) override;
  void Close() override;
  std::string Describe() const override;

  // Raises or drops DTR now (when open) and at every later reopen. FailedPrecondition when the
  // port is not open (the level is still remembered) or the device has no DTR (pty: ENOTTY).
  core::Status SetDtr(bool asserted);
  // Discards bytes received but not read, or written but not sent (TCFLSH).
  core::Status Flush(FlushQueue queue);

  const SerialPortOptions& options() const { return options_; }

 private:
  core::Status TryOpen();
  void Lose(IoStatus why, const std::string& what);
  core::Status ApplyDtr(bool asserted);

  SerialPortOptions options_;
  const core::Clock& clock_;
  int fd_ = -1;
  int dtr_wanted_ = -1;  // -1: follow options_.dtr; 0/1: the last SetDtr()
  core::TimeUs next_attempt_us_ = 0;
};

}  // namespace autopilot::drivers
