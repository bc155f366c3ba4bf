#include "test_util.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <filesystem>

namespace autopilot::drivers::testing_util {

namespace {
core::TimeUs Now() { return core::SteadyClock().NowUs(); }
}  // namespace

std::vector<std::uint8_t> ReadBytes(ByteSource& source, std::size_t n, core::DurationUs limit_us) {
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 512> buf{};
  const core::TimeUs end_us = Now() + limit_us;
  while (got.size() < n && Now() < end_us) {
    const IoResult r = source.ReadSome(buf, 20'000);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.bytes));
  }
  return got;
}

bool ReadUntilState(ByteSource& source, SourceState want, core::DurationUs limit_us) {
  std::array<std::uint8_t, 256> buf{};
  const core::TimeUs end_us = Now() + limit_us;
  while (source.state() != want && Now() < end_us) source.ReadSome(buf, 10'000);
  return source.state() == want;
}

bool ReadUntilStatus(ByteSource& source, IoStatus want, core::DurationUs limit_us) {
  std::array<std::uint8_t, 256> buf{};
  const core::TimeUs end_us = Now() + limit_us;
  while (Now() < end_us) {
    if (source.ReadSome(buf, 10'000).status == want) return true;
  }
  return false;
}

std::string MakeTempDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / (name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::vector<std::uint8_t> Bytes(const std::string& text) { return {text.begin(), text.end()}; }

std::vector<std::uint8_t> AllByteValues(std::size_t n) {
  std::vector<std::uint8_t> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(i & 0xff);
  return out;
}

}  // namespace autopilot::drivers::testing_util
