#pragma once
// Private helpers of the byte sources: real-time waits on one descriptor and errno texts.
// Thread-safety: all functions are reentrant.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "autopilot/core/time.hpp"
#include "autopilot/drivers/byte_source.hpp"

namespace autopilot::drivers::internal {

// "No such file or directory" (thread-safe, unlike strerror).
std::string ErrnoText(int error);
// Real monotonic time for waits inside one call; schedules use the injected clock instead.
core::TimeUs RealNowUs();
// Sleeps `us` (<= 0: returns at once).
void SleepUs(core::DurationUs us);
// Waits for `events` on `fd` until `deadline_us` (RealNowUs time). Returns the revents (0 on
// timeout), or -1 with errno set. EINTR restarts the wait.
int WaitFd(int fd, short events, core::TimeUs deadline_us);
// True for the errno values that mean the device or the peer is gone, not a transient failure.
bool IsGoneError(int error);
// Closes `fd` if open and sets it to -1.
void CloseFd(int& fd);
// Sets O_NONBLOCK and FD_CLOEXEC; false with errno on failure.
bool MakeNonBlocking(int fd);

struct WriteOutcome {
  std::size_t bytes = 0;
  int error = 0;           // errno of the failing write; 0 when none failed
  bool timed_out = false;  // stopped at the deadline with bytes left
};
// Writes all of `data` to a non-blocking `fd`, waiting for POLLOUT until `deadline_us`. Uses
// send(MSG_NOSIGNAL) when `is_socket` so a closed peer gives EPIPE instead of SIGPIPE.
WriteOutcome WriteUntil(int fd, std::span<const std::uint8_t> data, core::TimeUs deadline_us,
                        bool is_socket);

// A lost source's wait for its next reopen attempt at `next_attempt_us` (on `clock`, which may
// be virtual), sleeping at most until `deadline_us` (RealNowUs time). True when it is due now.
bool ReopenDue(const core::Clock& clock, core::TimeUs next_attempt_us, core::TimeUs deadline_us);

// The IoResult of a write, and the status to lose the source with when it failed (kData and
// kTimeout: keep it). `what` names the call in the error text ("write", "send").
struct WriteVerdict {
  IoResult result;
  IoStatus lose_with = IoStatus::kData;
  std::string error;
};
WriteVerdict JudgeWrite(const WriteOutcome& out, const char* what);

}  // namespace autopilot::drivers::internal
