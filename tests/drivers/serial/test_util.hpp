#pragma once
// Helpers of the byte-source tests: read a known number of bytes with a bound, wait for a state.

#include <cstdint>
#include <string>
#include <vector>

#include "autopilot/drivers/byte_source.hpp"
#include "autopilot/drivers/pty.hpp"

namespace autopilot::drivers::testing_util {

// Reads until `n` bytes arrived or `limit_us` (real time) passed; returns what arrived.
std::vector<std::uint8_t> ReadBytes(ByteSource& source, std::size_t n, core::DurationUs limit_us);
// Calls ReadSome (discarding data) until state() == `want` or `limit_us` passed; true if reached.
bool ReadUntilState(ByteSource& source, SourceState want, core::DurationUs limit_us);
// Calls ReadSome until it returns `want` or `limit_us` passed; true if seen.
bool ReadUntilStatus(ByteSource& source, IoStatus want, core::DurationUs limit_us);
// A fresh empty folder under the test temp dir.
std::string MakeTempDir(const std::string& name);
std::vector<std::uint8_t> Bytes(const std::string& text);
// Every byte value in turn (0x00..0xff, repeated), including XON/XOFF, CR, LF, ^C and ^D.
std::vector<std::uint8_t> AllByteValues(std::size_t n);
// The baud rate the tty at `path` reports through termios2 (-1 on failure).
int ReadBackBaud(const std::string& path);

}  // namespace autopilot::drivers::testing_util
